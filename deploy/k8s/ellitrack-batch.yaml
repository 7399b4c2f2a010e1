# `ellitrack batch` as a Kubernetes Indexed Job (documented here, not run by the tests).
# Pod I of N (JOB_COMPLETION_INDEX=I) tracks every N-th clip of the manifest into /data/out/NAME/;
# the pods share the volume without clashing. Keep `completions` and `--shards` equal.
#
#   kubectl apply -f deploy/k8s/ellitrack-batch.yaml
#   kubectl wait --for=condition=complete --timeout=24h job/ellitrack-batch
#   kubectl run ellitrack-report --rm -i --restart=Never --image=… -- ellitrack batch-report /data/out
#
# A failed pod is retried for its index alone (backoffLimitPerIndex, Kubernetes ≥ 1.29;
# older clusters retry under backoffLimit); a retried or re-applied index redoes only its
# unfinished clips. Resources as in deploy/slurm/ellitrack-batch.sbatch (one clip at a time,
# about one core, up to 565 MB for a 1080p clip with an H.264 output).
apiVersion: batch/v1
kind: Job
metadata:
  name: ellitrack-batch
spec:
  completionMode: Indexed
  completions: 4
  parallelism: 4
  backoffLimitPerIndex: 2
  maxFailedIndexes: 4
  template:
    spec:
      restartPolicy: Never
      # SIGTERM (eviction, pre-emption) stops ellitrack at a frame; give it time to close the outputs.
      terminationGracePeriodSeconds: 60
      containers:
        - name: ellitrack
          # An image holding the ellitrack binary and OpenCV 4.6's runtime libraries (Debian 12:
          # libopencv-videoio406, libopencv-imgcodecs406); build it from this repository.
          image: registry.example.org/ellitrack:0.1.0
          command: ["ellitrack", "batch", "/data/manifest.csv", "--out", "/data/out",
                    "--shards", "4", "--jobs", "1", "--no-progress", "-v"]
          resources:
            requests:
              cpu: "2"
              memory: 1Gi
            limits:
              memory: 1Gi
          volumeMounts:
            - name: data
              mountPath: /data
      volumes:
        - name: data
          persistentVolumeClaim:
            # ReadWriteMany: every pod writes its clips' folders under /data/out.
            claimName: ellitrack-data
