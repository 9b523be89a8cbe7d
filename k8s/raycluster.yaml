# A long-lived Ray cluster for gustwind experiments (KubeRay ray.io/v1 RayCluster).
#
# - head: GCS, dashboard/job server and the job's driver; num-cpus 0 so no env runner or
#   learner lands there and the driver keeps its CPU.
# - cpu workers: the env runners (PyBullet is single-threaded: one env runner per CPU).
#   The in-tree autoscaler adds pods (up to maxReplicas) when a trial's placement group does
#   not fit and removes them after idleTimeoutSeconds.
# - gpu workers (optional): learners with num_gpus_per_learner > 0 in the experiment YAML
#   land here; replicas 0 and minReplicas 0 so nothing runs (or costs) until asked for.
# Storage: every pod mounts the ReadWriteMany volume of storage.yaml at /mnt/gustwind-runs,
# where `gustwind train --storage /mnt/gustwind-runs` keeps trial state and checkpoints.
# Token authentication (authOptions.mode=token): KubeRay generates the token into a Secret
# and sets RAY_AUTH_MODE=token plus the token on every Ray container, so all processes of the
# cluster agree and nothing secret is written here.
apiVersion: ray.io/v1
kind: RayCluster
metadata:
  name: gustwind
  labels:
    app.kubernetes.io/name: gustwind-ray
    app.kubernetes.io/part-of: gustwind
spec:
  rayVersion: "2.60.1"
  authOptions:
    mode: token
  enableInTreeAutoscaling: true
  autoscalerOptions:
    upscalingMode: Default
    idleTimeoutSeconds: 120
    imagePullPolicy: IfNotPresent
    resources:
      requests:
        cpu: 250m
        memory: 512Mi
      limits:
        cpu: 500m
        memory: 1Gi
    securityContext:
      allowPrivilegeEscalation: false
      privileged: false
      runAsNonRoot: true
      capabilities:
        drop: ["ALL"]
  headGroupSpec:
    rayStartParams:
      num-cpus: "0"
      dashboard-host: "0.0.0.0"
    template:
      metadata:
        labels:
          app.kubernetes.io/name: gustwind-ray
          app.kubernetes.io/component: head
      spec:
        automountServiceAccountToken: false
        securityContext:
          runAsNonRoot: true
          runAsUser: 1000
          runAsGroup: 1000
          fsGroup: 1000
          seccompProfile:
            type: RuntimeDefault
        containers:
          - name: ray-head
            image: gustwind:0.1.0
            imagePullPolicy: IfNotPresent
            ports:
              - name: gcs
                containerPort: 6379
              - name: dashboard
                containerPort: 8265
              - name: client
                containerPort: 10001
            envFrom:
              - configMapRef:
                  name: gustwind-config
            resources:
              requests:
                cpu: "2"
                memory: 4Gi
              limits:
                cpu: "2"
                memory: 4Gi
            securityContext:
              allowPrivilegeEscalation: false
              privileged: false
              capabilities:
                drop: ["ALL"]
            volumeMounts:
              - name: ray-tmp
                mountPath: /tmp/ray
              - name: dshm
                mountPath: /dev/shm
              - name: runs
                mountPath: /mnt/gustwind-runs
        volumes:
          - name: ray-tmp
            emptyDir: {}
          - name: runs
            persistentVolumeClaim:
              claimName: gustwind-runs
          # Ray's object store lives in /dev/shm; the container default (64 MiB) is too small.
          - name: dshm
            emptyDir:
              medium: Memory
              sizeLimit: 1Gi
  workerGroupSpecs:
    - groupName: cpu
      replicas: 1
      minReplicas: 0
      maxReplicas: 8
      rayStartParams: {}
      template:
        metadata:
          labels:
            app.kubernetes.io/name: gustwind-ray
            app.kubernetes.io/component: cpu-worker
        spec:
          automountServiceAccountToken: false
          securityContext:
            runAsNonRoot: true
            runAsUser: 1000
            runAsGroup: 1000
            fsGroup: 1000
            seccompProfile:
              type: RuntimeDefault
          containers:
            - name: ray-worker
              image: gustwind:0.1.0
              imagePullPolicy: IfNotPresent
              envFrom:
                - configMapRef:
                    name: gustwind-config
              # Ray reads num-cpus from the CPU limit: 4 env runners per pod.
              resources:
                requests:
                  cpu: "4"
                  memory: 8Gi
                limits:
                  cpu: "4"
                  memory: 8Gi
              securityContext:
                allowPrivilegeEscalation: false
                privileged: false
                capabilities:
                  drop: ["ALL"]
              volumeMounts:
                - name: ray-tmp
                  mountPath: /tmp/ray
                - name: dshm
                  mountPath: /dev/shm
                - name: runs
                  mountPath: /mnt/gustwind-runs
          volumes:
            - name: ray-tmp
              emptyDir: {}
            - name: runs
              persistentVolumeClaim:
                claimName: gustwind-runs
            - name: dshm
              emptyDir:
                medium: Memory
                sizeLimit: 2Gi
    - groupName: gpu
      replicas: 0
      minReplicas: 0
      maxReplicas: 2
      rayStartParams: {}
      template:
        metadata:
          labels:
            app.kubernetes.io/name: gustwind-ray
            app.kubernetes.io/component: gpu-worker
        spec:
          automountServiceAccountToken: false
          securityContext:
            runAsNonRoot: true
            runAsUser: 1000
            runAsGroup: 1000
            fsGroup: 1000
            seccompProfile:
              type: RuntimeDefault
          tolerations:
            - key: nvidia.com/gpu
              operator: Exists
              effect: NoSchedule
          containers:
            - name: ray-worker
              # The default image build (PyPI's torch wheel) has CUDA; one image for all groups.
              image: gustwind:0.1.0
              imagePullPolicy: IfNotPresent
              envFrom:
                - configMapRef:
                    name: gustwind-config
              # Ray reads num-gpus from the nvidia.com/gpu limit.
              resources:
                requests:
                  cpu: "4"
                  memory: 16Gi
                  nvidia.com/gpu: "1"
                limits:
                  cpu: "4"
                  memory: 16Gi
                  nvidia.com/gpu: "1"
              securityContext:
                allowPrivilegeEscalation: false
                privileged: false
                capabilities:
                  drop: ["ALL"]
              volumeMounts:
                - name: ray-tmp
                  mountPath: /tmp/ray
                - name: dshm
                  mountPath: /dev/shm
                - name: runs
                  mountPath: /mnt/gustwind-runs
          volumes:
            - name: ray-tmp
              emptyDir: {}
            - name: runs
              persistentVolumeClaim:
                claimName: gustwind-runs
            - name: dshm
              emptyDir:
                medium: Memory
                sizeLimit: 4Gi
