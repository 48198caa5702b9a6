# State shared by the replicas and the study Job: data/ (the shipped datasets and polars, copied
# in at start, plus user datasets), runs/ (one SQLite run log per pod, user polars), studies/.
# ReadWriteMany because pods on different nodes mount it; on a cluster with ReadWriteOnce storage
# only, set accessModes to [ReadWriteOnce] and the Deployment to one replica.
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: wxroute-state
  namespace: wxroute
  labels:
    app.kubernetes.io/name: wxroute
spec:
  accessModes: [ReadWriteMany]
  resources:
    requests:
      storage: 10Gi
