apiVersion: apps/v1
kind: Deployment
metadata:
  name: wxroute-server
  namespace: wxroute
  labels:
    app.kubernetes.io/name: wxroute
    app.kubernetes.io/component: server
# ONE replica only, on SQLite: SQLite has one writer per file and its WAL needs shared memory on
# one host, so neither a second replica nor a rolling update (which runs the new pod beside the
# old one) may open the files: replicas 1 and strategy Recreate. For more, deploy/k8s (PostgreSQL).
spec:
  replicas: 1
  revisionHistoryLimit: 5
  selector:
    matchLabels:
      app.kubernetes.io/name: wxroute
      app.kubernetes.io/component: server
  strategy:
    type: Recreate
  template:
    metadata:
      labels:
        app.kubernetes.io/name: wxroute
        app.kubernetes.io/component: server
      annotations:
        prometheus.io/scrape: "true"
        prometheus.io/port: "8080"
        prometheus.io/path: /metrics
    spec:
      # SIGTERM: health NOT_SERVING (the readiness probe takes the pod out of the Services),
      # running solves finish within drain_ms (10 s), exit 0; well inside this grace period.
      terminationGracePeriodSeconds: 30
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        fsGroup: 10001
        seccompProfile:
          type: RuntimeDefault
      initContainers:
        # The shipped datasets and polars into the shared data directory, next to user datasets
        # (shipped files are overwritten with the image's, user files are left alone).
        - name: seed-data
          image: wxroute:latest
          imagePullPolicy: IfNotPresent
          command: ["cp", "-R", "-f", "/opt/wxroute/data/.", "/var/lib/wxroute/data/"]
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities:
              drop: [ALL]
          resources:
            requests:
              cpu: 50m
              memory: 32Mi
            limits:
              cpu: 500m
              memory: 128Mi
          volumeMounts:
            - name: state
              mountPath: /var/lib/wxroute/data
              subPath: data
      containers:
        - name: wxroute-server
          image: wxroute:latest
          imagePullPolicy: IfNotPresent
          # The image's entrypoint is wxroute-server. The file sets everything but the stores:
          # the SQLite run log and study store on the volume (one writer: this one pod).
          args:
            - --config
            - /etc/wxroute/server.json
            - --db
            - /var/lib/wxroute/runs/runs.db
            - --study-db
            - /var/lib/wxroute/runs/studies.db
          ports:
            - name: grpc
              containerPort: 50051
              protocol: TCP
            - name: http
              containerPort: 8080
              protocol: TCP
          # Kubernetes' own gRPC probe asks grpc.health.v1.Health/Check (service ""), which the
          # server answers SERVING once it listens and NOT_SERVING from SIGTERM on. Readiness is
          # GET /readyz on the REST port: 200 only when the REST side answers and the gRPC side
          # answers its health check SERVING too (503 from SIGTERM on), so a pod with either
          # transport down leaves the Services.
          startupProbe:
            grpc:
              port: 50051
            periodSeconds: 2
            failureThreshold: 30
          readinessProbe:
            httpGet:
              path: /readyz
              port: 8080
            periodSeconds: 5
            timeoutSeconds: 3
            failureThreshold: 2
          livenessProbe:
            grpc:
              port: 50051
            periodSeconds: 10
            timeoutSeconds: 5
            failureThreshold: 3
          resources:
            # workers: 2 solver threads; cache_bytes 768 MiB of datasets and polars in memory.
            requests:
              cpu: "1"
              memory: 1Gi
            limits:
              cpu: "2"
              memory: 2Gi
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities:
              drop: [ALL]
          volumeMounts:
            - name: config
              mountPath: /etc/wxroute
              readOnly: true
            - name: state
              mountPath: /var/lib/wxroute/data
              subPath: data
            - name: state
              mountPath: /var/lib/wxroute/runs
              subPath: runs
            - name: tmp
              mountPath: /tmp
      volumes:
        - name: config
          configMap:
            name: wxroute-server-config
        - name: state
          persistentVolumeClaim:
            claimName: wxroute-state
        - name: tmp
          emptyDir:
            sizeLimit: 256Mi
