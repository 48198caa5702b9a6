# kubectl apply -k deploy/k8s/sqlite: ONE wxroute-server on SQLite (its run log and study store
# on the shared volume), no database to run. Never more than one replica (sqlite/deployment.yaml
# says why); for more, deploy/k8s (PostgreSQL).
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
namespace: wxroute
resources:
  - ../base
  - deployment.yaml
images:
  - name: wxroute
    newName: wxroute
    newTag: latest
