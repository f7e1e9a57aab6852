# One image rendered by many pods: a Kubernetes Indexed Job. Pod INDEX (JOB_COMPLETION_INDEX, set by
# Kubernetes for completionMode: Indexed) renders samples INDEX*SPP .. INDEX*SPP+SPP-1 with the same
# seed into /work/shard_INDEX.exr on a shared volume; the merge Job below waits in an init container
# until all SHARDS shards are there, then writes /work/final.exr (= one render of SHARDS*SPP spp up to
# float rounding). Apply everything at once:
#
#   kubectl apply -f assets/scaleout/k8s-indexed-job.yaml
#   kubectl wait --for=condition=complete job/ashlight-merge --timeout=2h
#
# Shards write atomically (a hidden temporary file renamed into place), so a shard_*.exr the init
# container sees is complete; a failed pod is retried by the Job (backoffLimitPerIndex) and its index
# rendered again with the same samples. To scale, change completions, parallelism and SHARDS together
# (three places, marked). The image must hold the ashlight binary and a Vulkan driver (the GPU's, or
# Mesa's lavapipe for CPU nodes); `ashlight:latest` is a placeholder for it. The volume must be
# ReadWriteMany (NFS, CephFS, a cloud file store) since every pod writes to it.
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: ashlight-scaleout
spec:
  accessModes: [ReadWriteMany]
  resources:
    requests:
      storage: 1Gi
---
apiVersion: batch/v1
kind: Job
metadata:
  name: ashlight-shards
spec:
  completionMode: Indexed
  completions: 16   # SHARDS
  parallelism: 16   # how many pods at once (at most SHARDS)
  backoffLimitPerIndex: 2
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: render
          image: ashlight:latest
          env:
            - name: SPP
              value: "64"
            - name: SEED
              value: "0"
          command: ["/bin/sh", "-c"]
          args:
            - >-
              ashlight render --res 256x256
              --spp-offset $((JOB_COMPLETION_INDEX*SPP)) --spp $SPP --seed $SEED
              -o /work/shard_$JOB_COMPLETION_INDEX.exr
          resources:
            limits:
              nvidia.com/gpu: 1
          volumeMounts:
            - name: work
              mountPath: /work
      volumes:
        - name: work
          persistentVolumeClaim:
            claimName: ashlight-scaleout
---
apiVersion: batch/v1
kind: Job
metadata:
  name: ashlight-merge
spec:
  backoffLimit: 2
  template:
    spec:
      restartPolicy: Never
      initContainers:
        - name: wait-for-shards
          image: ashlight:latest
          env:
            - name: SHARDS
              value: "16"   # SHARDS
          command: ["/bin/sh", "-c"]
          args:
            - >-
              until [ "$(ls /work/shard_*.exr 2>/dev/null | wc -l)" -ge "$SHARDS" ];
              do echo "$(ls /work/shard_*.exr 2>/dev/null | wc -l) of $SHARDS shards"; sleep 10; done
          volumeMounts:
            - name: work
              mountPath: /work
      containers:
        - name: merge
          image: ashlight:latest
          command: ["/bin/sh", "-c"]
          args:
            - ashlight merge /work/shard_*.exr -o /work/final.exr
          volumeMounts:
            - name: work
              mountPath: /work
      volumes:
        - name: work
          persistentVolumeClaim:
            claimName: ashlight-scaleout
