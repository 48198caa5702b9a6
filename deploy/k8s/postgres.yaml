# PostgreSQL for the run log and the study store of every replica: the official image, one pod,
# its data on its own ReadWriteOnce volume (volumeClaimTemplates). The password is the Secret
# wxroute-postgres's key `password`, which the servers read too (create it first, see
# deploy/README.md). With an external database instead, leave this file out of
# kustomization.yaml and put that database's URL in the Secret's key `url`.
apiVersion: v1
kind: Service
metadata:
  name: wxroute-postgres
  namespace: wxroute
  labels:
    app.kubernetes.io/name: wxroute
    app.kubernetes.io/component: postgres
spec:
  clusterIP: None
  selector:
    app.kubernetes.io/name: wxroute
    app.kubernetes.io/component: postgres
  ports:
    - name: postgres
      port: 5432
      targetPort: postgres
      protocol: TCP
---
apiVersion: apps/v1
kind: StatefulSet
metadata:
  name: wxroute-postgres
  namespace: wxroute
  labels:
    app.kubernetes.io/name: wxroute
    app.kubernetes.io/component: postgres
spec:
  serviceName: wxroute-postgres
  replicas: 1
  selector:
    matchLabels:
      app.kubernetes.io/name: wxroute
      app.kubernetes.io/component: postgres
  template:
    metadata:
      labels:
        app.kubernetes.io/name: wxroute
        app.kubernetes.io/component: postgres
    spec:
      # A fast shutdown (SIGTERM) checkpoints; give it time.
      terminationGracePeriodSeconds: 60
      securityContext:
        # the postgres user of the official Debian-based image
        runAsNonRoot: true
        runAsUser: 999
        runAsGroup: 999
        fsGroup: 999
        seccompProfile:
          type: RuntimeDefault
      containers:
        - name: postgres
          image: docker.io/library/postgres:15-bookworm
          imagePullPolicy: IfNotPresent
          env:
            - name: POSTGRES_USER
              value: wxroute
            - name: POSTGRES_DB
              value: wxroute
            - name: POSTGRES_PASSWORD_FILE
              value: /etc/wxroute-db/password
            # A directory below the volume's root (which may hold lost+found).
            - name: PGDATA
              value: /var/lib/postgresql/data/pgdata
          ports:
            - name: postgres
              containerPort: 5432
              protocol: TCP
          startupProbe:
            exec:
              command: ["pg_isready", "-q", "-h", "127.0.0.1", "-U", "wxroute", "-d", "wxroute"]
            periodSeconds: 2
            failureThreshold: 60
          readinessProbe:
            exec:
              command: ["pg_isready", "-q", "-h", "127.0.0.1", "-U", "wxroute", "-d", "wxroute"]
            periodSeconds: 5
            timeoutSeconds: 3
          livenessProbe:
            exec:
              command: ["pg_isready", "-q", "-h", "127.0.0.1", "-U", "wxroute", "-d", "wxroute"]
            periodSeconds: 10
            timeoutSeconds: 5
            failureThreshold: 6
          resources:
            requests:
              cpu: 500m
              memory: 512Mi
            limits:
              cpu: "2"
              memory: 2Gi
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities:
              drop: [ALL]
          volumeMounts:
            - name: pgdata
              mountPath: /var/lib/postgresql/data
            - name: db-secret
              mountPath: /etc/wxroute-db
              readOnly: true
            # the read-only root's writable places: the socket directory and /tmp
            - name: run
              mountPath: /var/run/postgresql
            - name: tmp
              mountPath: /tmp
      volumes:
        - name: db-secret
          secret:
            secretName: wxroute-postgres
            items:
              - key: password
                path: password
        - name: run
          emptyDir:
            sizeLimit: 16Mi
        - name: tmp
          emptyDir:
            sizeLimit: 256Mi
  volumeClaimTemplates:
    - metadata:
        name: pgdata
        labels:
          app.kubernetes.io/name: wxroute
          app.kubernetes.io/component: postgres
      spec:
        accessModes: [ReadWriteOnce]
        resources:
          requests:
            storage: 20Gi
