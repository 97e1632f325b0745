# A dfav sweep as a Kubernetes Indexed Job: the pod with completion index I (of N) runs shard
# I/N of the sweep into /results/shard-I on a shared volume. When the Job is complete, apply
# sweep-merge-job.yaml to merge the shards (docs/sweeps.md, "On Kubernetes"):
#   kubectl apply -f scripts/k8s/sweep-indexed-job.yaml
#   kubectl wait --for=condition=complete job/dfav-sweep --timeout=24h
#   kubectl apply -f scripts/k8s/sweep-merge-job.yaml
# The image is one you build with dfav's binaries on PATH and the repository's sweeps/ and
# scenarios/ under /opt/dfav. N appears twice below (completions and --shard): keep them equal.
apiVersion: batch/v1
kind: Job
metadata:
  name: dfav-sweep
spec:
  completionMode: Indexed
  completions: 8
  parallelism: 8
  backoffLimit: 8
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: shard
          image: registry.example.com/dfav:latest
          command: ["/bin/sh", "-c"]
          # JOB_COMPLETION_INDEX is set by Kubernetes in every pod of an Indexed Job. --resume:
          # a retried pod continues its shard instead of starting it again.
          args:
            - >-
              exec dfav sweep /opt/dfav/sweeps/to1-takeoff-map.toml
              --out /results/shard-${JOB_COMPLETION_INDEX}
              --shard ${JOB_COMPLETION_INDEX}/8 --resume
          env:
            - name: IOX2_LOG_LEVEL
              value: Error
          resources:
            requests: { cpu: "2", memory: 1Gi }
            limits: { cpu: "2", memory: 1Gi }
          volumeMounts:
            - { name: results, mountPath: /results }
            # iceoryx2's shared memory and the sweep's iceoryx2 root live in /dev/shm; a
            # container's default /dev/shm is small (64 MiB).
            - { name: shm, mountPath: /dev/shm }
      volumes:
        - name: results
          persistentVolumeClaim: { claimName: dfav-sweep-results } # ReadWriteMany
        - name: shm
          emptyDir: { medium: Memory, sizeLimit: 512Mi }
