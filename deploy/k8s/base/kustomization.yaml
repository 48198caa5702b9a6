# What both variants share: the namespace, the server's configuration, the state volume, the
# Services. Not applied alone: deploy/k8s (PostgreSQL, two replicas) or deploy/k8s/sqlite (one).
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
namespace: wxroute
resources:
  - namespace.yaml
  - configmap.yaml
  - pvc.yaml
  - service.yaml
