# The ordinary Service: one virtual IP for the REST API (8080) and gRPC (50051). A gRPC client
# keeps one HTTP/2 connection, so through this Service all of its calls go to one pod.
apiVersion: v1
kind: Service
metadata:
  name: wxroute
  namespace: wxroute
  labels:
    app.kubernetes.io/name: wxroute
    app.kubernetes.io/component: server
spec:
  type: ClusterIP
  selector:
    app.kubernetes.io/name: wxroute
    app.kubernetes.io/component: server
  ports:
    - name: grpc
      port: 50051
      targetPort: grpc
      protocol: TCP
      appProtocol: kubernetes.io/h2c
    - name: http
      port: 8080
      targetPort: http
      protocol: TCP
      appProtocol: http
---
# The headless Service: DNS answers with every ready pod's address, so a gRPC client with the
# round_robin policy spreads a study's solves over all replicas:
#   dns:///wxroute-headless.wxroute.svc.cluster.local:50051
apiVersion: v1
kind: Service
metadata:
  name: wxroute-headless
  namespace: wxroute
  labels:
    app.kubernetes.io/name: wxroute
    app.kubernetes.io/component: server
spec:
  clusterIP: None
  publishNotReadyAddresses: false
  selector:
    app.kubernetes.io/name: wxroute
    app.kubernetes.io/component: server
  ports:
    - name: grpc
      port: 50051
      targetPort: grpc
      protocol: TCP
      appProtocol: kubernetes.io/h2c
