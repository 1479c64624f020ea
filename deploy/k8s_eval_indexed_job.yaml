# A Kubernetes Indexed Job: pod i runs shard i of `completions` (probeact reads JOB_COMPLETION_INDEX and takes
# the count from --shard-count). Results go to a shared volume, one file per index; a restarted pod resumes it.
# Then: probeact merge --manifest /data/manifest.json --results /data/results/shard-*.jsonl --out /data/all.jsonl
apiVersion: batch/v1
kind: Job
metadata:
  name: probeact-eval
spec:
  completionMode: Indexed
  completions: 16
  parallelism: 16
  backoffLimitPerIndex: 3
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: eval
          image: probeact:latest # an image with the probeact binary and a ./setup.sh-populated .deps
          env:
            - name: PROBEACT_DEPS
              value: /opt/probeact/.deps
            # Declared so that $(JOB_COMPLETION_INDEX) expands in the args below (Kubernetes expands only
            # variables listed in `env`); probeact also reads it directly.
            - name: JOB_COMPLETION_INDEX
              valueFrom:
                fieldRef:
                  fieldPath: metadata.annotations['batch.kubernetes.io/job-completion-index']
          command: ["probeact", "eval",
                    "--manifest", "/data/manifest.json",
                    "--weights", "/opt/probeact/eval/weights/bc_spatial.safetensors",
                    "--probe", "/opt/probeact/eval/weights/probe_spatial.safetensors",
                    "--shard-count", "16", "--jobs", "4", "--quiet",
                    "--out", "/data/results/shard-$(JOB_COMPLETION_INDEX).jsonl"]
          resources:
            requests: {cpu: "4", memory: 8Gi}
          volumeMounts:
            - {name: data, mountPath: /data}
      volumes:
        - name: data
          persistentVolumeClaim: {claimName: probeact-results}
