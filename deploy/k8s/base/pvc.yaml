# Files shared by the replicas and the study Job: data/ (the shipped datasets and polars, copied
# in at start, plus user datasets), polars/ (user polars), studies/ (the Job's shards), and, in
# the SQLite variant only (deploy/k8s/sqlite, one replica), runs/ (its run log and study store).
# ReadWriteMany because pods on different nodes mount it; on a cluster with ReadWriteOnce storage
# only, set accessModes to [ReadWriteOnce] and run the SQLite variant (one replica) or keep the
# replicas on one node.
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
