# A study in shards: one pod per shard, each solving every 4th departure from its index
# (--shard INDEX/COUNT with COUNT = completions), through the headless Service so that each
# shard's solves are spread over all server replicas (round_robin). Results go to the shared
# volume, one folder per study, each shard writing its own files: its study store (--store,
# SQLite: one writer per file, so one file per shard; a retried pod resumes from it, solving only
# what is missing) and its statistics, CSV tables and SVG figures (--out). The root file system
# is read-only, so both must be on the volume.
# Run another study: copy this file, change metadata.name, the arguments and --out.
apiVersion: batch/v1
kind: Job
metadata:
  name: wxroute-study-moorea-hivaoa
  namespace: wxroute
  labels:
    app.kubernetes.io/name: wxroute
    app.kubernetes.io/component: study
spec:
  completionMode: Indexed
  completions: 4
  parallelism: 4
  backoffLimit: 8
  ttlSecondsAfterFinished: 604800
  template:
    metadata:
      labels:
        app.kubernetes.io/name: wxroute
        app.kubernetes.io/component: study
    spec:
      restartPolicy: Never
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        fsGroup: 10001
        seccompProfile:
          type: RuntimeDefault
      containers:
        - name: study
          image: wxroute:latest
          imagePullPolicy: IfNotPresent
          command: ["wxroute"]
          args:
            - study
            - --from
            - "-17.53,-149.83"
            - --to
            - "-9.80,-139.03"
            - --depart-from
            - "2000-07-01T00:00:00Z"
            - --depart-to
            - "2000-07-15T00:00:00Z"
            - --every
            - 6h
            - --weather
            - tahiti-2000-07
            - --polar
            - boeck-v2
            - --server
            - dns:///wxroute-headless.wxroute.svc.cluster.local:50051
            # The same value as JOB_COMPLETION_INDEX, which Kubernetes sets in Indexed Jobs;
            # taken from the annotation here so that $(...) expansion needs no shell.
            - --shard
            - $(SHARD_INDEX)/4
            - --store
            - /var/lib/wxroute/studies/moorea-hivaoa-2000-07/shard-$(SHARD_INDEX).db
            - --out
            - /var/lib/wxroute/studies/moorea-hivaoa-2000-07/shard-$(SHARD_INDEX)
          env:
            - name: SHARD_INDEX
              valueFrom:
                fieldRef:
                  fieldPath: metadata.annotations['batch.kubernetes.io/job-completion-index']
          resources:
            requests:
              cpu: 100m
              memory: 128Mi
            limits:
              cpu: 500m
              memory: 512Mi
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities:
              drop: [ALL]
          volumeMounts:
            - name: state
              mountPath: /var/lib/wxroute/studies
              subPath: studies
            - name: tmp
              mountPath: /tmp
      volumes:
        - name: state
          persistentVolumeClaim:
            claimName: wxroute-state
        - name: tmp
          emptyDir:
            sizeLimit: 64Mi
