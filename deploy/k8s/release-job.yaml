# A sharded datagrace release on Kubernetes (docs/scaling.md): an Indexed Job of N fit
# pods (take, QC, angles, fROM fit), an Indexed Job of N mesh pods (each user's fROM on the
# Θ_bound mesh, which every mesh pod reduces from the N fit shards), an Indexed Job of N
# labels pods (each user's labels at Θ_union, which every labels pod ORs from the N mesh
# shards), then a merge Job (the tables, the splits, the seal), all on one ReadWriteMany
# volume holding raw/, shards/ and releases/. Apply each step once the one before is
# complete:
#
#   kubectl apply -f deploy/k8s/release-job.yaml -l step=storage
#   kubectl apply -f deploy/k8s/release-job.yaml -l step=fit
#   kubectl wait --for=condition=complete --timeout=24h job/datagrace-fit
#   kubectl apply -f deploy/k8s/release-job.yaml -l step=mesh
#   kubectl wait --for=condition=complete --timeout=24h job/datagrace-mesh
#   kubectl apply -f deploy/k8s/release-job.yaml -l step=labels
#   kubectl wait --for=condition=complete --timeout=24h job/datagrace-labels
#   kubectl apply -f deploy/k8s/release-job.yaml -l step=merge
#
# An index that fails past its retries fails its Job; fix the cause, then
# `kubectl delete job datagrace-fit` (or datagrace-mesh, datagrace-labels) and apply that
# step again: whole shards are kept, so only the failed index is computed. Then go on as
# above.
#
# N is `completions` (= `parallelism` or less) and DATAGRACE_SHARDS in the three Indexed
# Jobs: change all of them together. VERSION and SOURCE_DATE_EPOCH must be the same in every
# Job.
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: datagrace-data
  labels:
    app: datagrace
    step: storage
spec:
  accessModes: [ReadWriteMany]
  resources:
    requests:
      storage: 500Gi
---
apiVersion: batch/v1
kind: Job
metadata:
  name: datagrace-fit
  labels:
    app: datagrace
    step: fit
spec:
  completionMode: Indexed
  completions: 100
  parallelism: 100
  backoffLimitPerIndex: 2
  maxFailedIndexes: 0
  template:
    metadata:
      labels:
        app: datagrace
        step: fit
    spec:
      restartPolicy: Never
      containers:
        - name: fit
          image: ghcr.io/datagrace/datagrace:0.1.0
          command: ["/bin/sh", "-c"]
          # A whole shard (its shard.json written last) is kept: re-applying the Job after
          # a failure computes only the indexes that have none (docs/scaling.md).
          args:
            - >-
              shard="/data/shards/shard-$JOB_COMPLETION_INDEX-of-$DATAGRACE_SHARDS";
              if [ -f "$shard/shard.json" ]; then echo "$shard is whole: kept"; exit 0; fi;
              exec datagrace release /data/raw --version "$VERSION"
              --shard "$JOB_COMPLETION_INDEX/$DATAGRACE_SHARDS" --phase fit --out /data/shards
          env:
            - name: DATAGRACE_SHARDS
              value: "100"
            - name: VERSION
              value: "1.0.0"
            - name: SOURCE_DATE_EPOCH
              value: "1797120000"
            - name: RAYON_NUM_THREADS
              value: "2"
          resources:
            requests:
              cpu: "2"
              memory: 2Gi
            limits:
              memory: 2Gi
          volumeMounts:
            - name: data
              mountPath: /data
      volumes:
        - name: data
          persistentVolumeClaim:
            claimName: datagrace-data
---
apiVersion: batch/v1
kind: Job
metadata:
  name: datagrace-mesh
  labels:
    app: datagrace
    step: mesh
spec:
  completionMode: Indexed
  completions: 100
  parallelism: 100
  backoffLimitPerIndex: 2
  maxFailedIndexes: 0
  template:
    metadata:
      labels:
        app: datagrace
        step: mesh
    spec:
      restartPolicy: Never
      containers:
        - name: mesh
          image: ghcr.io/datagrace/datagrace:0.1.0
          command: ["/bin/sh", "-c"]
          # A whole shard (its mesh.json written last) is kept: re-applying the Job after
          # a failure computes only the indexes that have none (docs/scaling.md).
          args:
            - >-
              shard="/data/shards/mesh-$JOB_COMPLETION_INDEX-of-$DATAGRACE_SHARDS";
              if [ -f "$shard/mesh.json" ]; then echo "$shard is whole: kept"; exit 0; fi;
              exec datagrace release /data/raw --version "$VERSION"
              --shard "$JOB_COMPLETION_INDEX/$DATAGRACE_SHARDS" --phase mesh --out /data/shards
          env:
            - name: DATAGRACE_SHARDS
              value: "100"
            - name: VERSION
              value: "1.0.0"
            - name: SOURCE_DATE_EPOCH
              value: "1797120000"
            - name: RAYON_NUM_THREADS
              value: "2"
          resources:
            requests:
              cpu: "2"
              memory: 2Gi
            limits:
              memory: 2Gi
          volumeMounts:
            - name: data
              mountPath: /data
      volumes:
        - name: data
          persistentVolumeClaim:
            claimName: datagrace-data
---
apiVersion: batch/v1
kind: Job
metadata:
  name: datagrace-labels
  labels:
    app: datagrace
    step: labels
spec:
  completionMode: Indexed
  completions: 100
  parallelism: 100
  backoffLimitPerIndex: 2
  maxFailedIndexes: 0
  template:
    metadata:
      labels:
        app: datagrace
        step: labels
    spec:
      restartPolicy: Never
      containers:
        - name: labels
          image: ghcr.io/datagrace/datagrace:0.1.0
          command: ["/bin/sh", "-c"]
          # A whole shard (its labels.json written last) is kept: re-applying the Job after
          # a failure computes only the indexes that have none (docs/scaling.md).
          args:
            - >-
              shard="/data/shards/labels-$JOB_COMPLETION_INDEX-of-$DATAGRACE_SHARDS";
              if [ -f "$shard/labels.json" ]; then echo "$shard is whole: kept"; exit 0; fi;
              exec datagrace release /data/raw --version "$VERSION"
              --shard "$JOB_COMPLETION_INDEX/$DATAGRACE_SHARDS" --phase labels --out /data/shards
          env:
            - name: DATAGRACE_SHARDS
              value: "100"
            - name: VERSION
              value: "1.0.0"
            - name: SOURCE_DATE_EPOCH
              value: "1797120000"
            - name: RAYON_NUM_THREADS
              value: "2"
          resources:
            requests:
              cpu: "2"
              memory: 2Gi
            limits:
              memory: 2Gi
          volumeMounts:
            - name: data
              mountPath: /data
      volumes:
        - name: data
          persistentVolumeClaim:
            claimName: datagrace-data
---
apiVersion: batch/v1
kind: Job
metadata:
  name: datagrace-merge
  labels:
    app: datagrace
    step: merge
spec:
  completions: 1
  backoffLimit: 0
  template:
    metadata:
      labels:
        app: datagrace
        step: merge
    spec:
      restartPolicy: Never
      containers:
        - name: merge
          image: ghcr.io/datagrace/datagrace:0.1.0
          command: ["/bin/sh", "-c"]
          args:
            - >-
              exec datagrace merge /data/shards --version "$VERSION"
              --out /data/releases --raw /data/raw
          env:
            - name: VERSION
              value: "1.0.0"
            - name: SOURCE_DATE_EPOCH
              value: "1797120000"
          resources:
            requests:
              cpu: "2"
              memory: 8Gi
            limits:
              memory: 8Gi
          volumeMounts:
            - name: data
              mountPath: /data
      volumes:
        - name: data
          persistentVolumeClaim:
            claimName: datagrace-data
