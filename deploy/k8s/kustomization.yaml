# kubectl apply -k deploy/k8s   (the study Job separately: kubectl apply -f deploy/k8s/study-job.yaml)
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
namespace: wxroute
resources:
  - namespace.yaml
  - configmap.yaml
  - pvc.yaml
  - service.yaml
  - deployment.yaml
images:
  - name: wxroute
    newName: wxroute
    newTag: latest
