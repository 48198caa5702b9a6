# wxroute-server's configuration file (--config): JSON whose keys are the long flag names'
# fields in server/server_config.cc; unknown keys or wrong types stop the server at start.
# tests/deploy/k8s_validate_test.sh starts the real server with this file. Both Deployments set
# the stores with flags (--db, --study-db), which override db_path here.
apiVersion: v1
kind: ConfigMap
metadata:
  name: wxroute-server-config
  namespace: wxroute
  labels:
    app.kubernetes.io/name: wxroute
    app.kubernetes.io/component: server
data:
  server.json: |
    {
      "grpc_listen": "0.0.0.0:50051",
      "http_listen": "0.0.0.0:8080",
      "db_path": "/var/lib/wxroute/runs/runs.db",
      "data_dir": "/var/lib/wxroute/data",
      "web_dir": "/opt/wxroute/web",
      "workers": 2,
      "queue_capacity": 16,
      "cache_bytes": 805306368,
      "max_request_bytes": 1048576,
      "max_arcs_per_grid": 250000000,
      "http_timeout_ms": 120000,
      "drain_ms": 10000
    }
