# Renders a batch manifest as a Kubernetes Indexed Job of 8 pods: pod k
# renders shard k/8 (vkshade batch --shard auto reads JOB_COMPLETION_INDEX;
# VKSHADE_SHARD_COUNT must equal `completions`), skipping frames whose output
# exists, so a pod that is preempted and re-run finishes only what is
# missing. The image is the one the repository's Dockerfile builds.
apiVersion: batch/v1
kind: Job
metadata:
  name: vkshade-frames
spec:
  completionMode: Indexed
  completions: 8
  parallelism: 8
  backoffLimitPerIndex: 3
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: vkshade
          image: registry.example.com/vkshade:latest
          args: ["batch", "/frames/frames.json", "--shard", "auto", "--skip-existing", "--json"]
          env:
            - name: VKSHADE_SHARD_COUNT
              value: "8"
          resources:
            limits:
              nvidia.com/gpu: 1
              memory: 8Gi
          volumeMounts:
            - { name: frames, mountPath: /frames }
      volumes:
        - name: frames
          persistentVolumeClaim: { claimName: frames }
