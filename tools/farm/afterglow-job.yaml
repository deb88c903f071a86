# A sequence as a Kubernetes Indexed Job: pod i renders chunk i with tools/farm/chunk.sbatch (the same
# script as the Slurm array; it takes the index from JOB_COMPLETION_INDEX). docs/farm.md has the commands.
#
# Needs Kubernetes 1.29 or later (backoffLimitPerIndex and the FailIndex action, beta in 1.29, GA in
# 1.33), an image with the renderer and this checkout's tools/ and scenes/ (below: /opt/afterglow, with
# the binary at /opt/afterglow/build/afterglow), and a ReadWriteMany volume for the frames.
# Here: 10,000 frames in chunks of 500 (the pre-roll of 44 adds 8.8 %), so completions = 20.
apiVersion: batch/v1
kind: Job
metadata:
  name: afterglow-seq
spec:
  completionMode: Indexed
  completions: 20            # ceil(FARM_FRAMES / FARM_CHUNK)
  parallelism: 20            # pods at once
  backoffLimitPerIndex: 2    # each index is retried at most twice (as tools/farm/submit.sh resubmits)
  maxFailedIndexes: 5        # past this many failed indices the whole Job fails
  podFailurePolicy:
    rules:
      # 2: bad input (a scene or flag error) fails the same way everywhere: that index fails, no retry.
      - action: FailIndex
        onExitCodes:
          containerName: render
          operator: In
          values: [2]
      # 75: transient (the device was lost, memory ran out): retried, counted against backoffLimitPerIndex.
      # A retried pod runs with --resume, so it writes from the chunk's first missing frame.
      - action: Count
        onExitCodes:
          containerName: render
          operator: In
          values: [75]
      # A pod evicted or preempted (node drain, priority) is retried without counting.
      - action: Ignore
        onPodConditions:
          - type: DisruptionTarget
      # Every other exit (1, 3 no usable device on that node, 130 or 143 interrupted) is counted too (the
      # default).
  template:
    spec:
      restartPolicy: Never   # required by podFailurePolicy: a failed pod is replaced, not restarted
      containers:
        - name: render
          image: registry.example.com/afterglow:latest   # your image with the renderer (see above)
          command: ["/opt/afterglow/tools/farm/chunk.sbatch"]
          # Extra render flags, passed to the renderer as they are.
          args: ["--size", "1920x1080", "--camera-path", "orbit:0.036", "--spp", "1"]
          env:
            - name: AFTERGLOW_BIN
              value: /opt/afterglow/build/afterglow
            - name: FARM_SCENE
              value: /opt/afterglow/scenes/paper.json
            - name: FARM_OUT
              value: /frames/seq/f_%05d.exr
            - name: FARM_FRAMES
              value: "10000"
            - name: FARM_CHUNK
              value: "500"
            # FARM_PREROLL unset: the renderer's default (44 at alpha 0.1).
            - name: LP_NUM_THREADS     # lavapipe's threads, as many as the CPUs requested
              value: "1"
          resources:
            requests:
              cpu: "1"
              memory: 2Gi
            limits:
              cpu: "1"
              memory: 2Gi
          volumeMounts:
            - name: frames
              mountPath: /frames
      volumes:
        - name: frames
          persistentVolumeClaim:
            claimName: afterglow-frames   # ReadWriteMany, shared by every pod
