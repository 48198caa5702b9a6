# kubectl apply -k deploy/k8s   (the study Job separately: kubectl apply -f deploy/k8s/study-job.yaml)
# Two wxroute-server replicas on one PostgreSQL database: the StatefulSet in postgres.yaml, or an
# external database (the Secret wxroute-postgres names it; see deploy/README.md). One replica on
# SQLite instead: deploy/k8s/sqlite.
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
namespace: wxroute
resources:
  - base
  - postgres.yaml
  - deployment.yaml
images:
  - name: wxroute
    newName: wxroute
    newTag: latest
