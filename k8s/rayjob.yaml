# Runs one experiment YAML on the RayCluster of raycluster.yaml (clusterSelector), logging to
# the MLflow server of mlflow.yaml. For another experiment copy this file (or patch it in a
# kustomize overlay) and change metadata.name and the YAML path in entrypoint.
#
# The image holds the project at /home/ray/gustwind (Dockerfile WORKDIR), so the experiment
# path is relative to it; the driver runs on the head pod, which has MLFLOW_TRACKING_URI from
# the gustwind-config ConfigMap; runtimeEnvYAML passes it again so it reaches every worker
# even when the cluster was started from another ConfigMap.
apiVersion: ray.io/v1
kind: RayJob
metadata:
  name: gustwind-smoke
  labels:
    app.kubernetes.io/name: gustwind-job
    app.kubernetes.io/part-of: gustwind
spec:
  # --storage: the shared volume of storage.yaml, mounted on every pod (raycluster.yaml).
  entrypoint: cd /home/ray/gustwind && gustwind train experiments/smoke.yaml --storage /mnt/gustwind-runs
  runtimeEnvYAML: |
    env_vars:
      MLFLOW_TRACKING_URI: "http://mlflow:5000"
  clusterSelector:
    ray.io/cluster: gustwind
  # The cluster outlives the job (clusterSelector): KubeRay forbids shutting it down here.
  shutdownAfterJobFinishes: false
  submissionMode: K8sJobMode
  backoffLimit: 0
  # A paper-sized run took about 3 h on one workstation (paper, section 4); the smoke run
  # needs minutes. Raise this for real experiments.
  activeDeadlineSeconds: 3600
  submitterPodTemplate:
    metadata:
      labels:
        app.kubernetes.io/name: gustwind-job-submitter
    spec:
      restartPolicy: Never
      automountServiceAccountToken: false
      securityContext:
        runAsNonRoot: true
        runAsUser: 1000
        runAsGroup: 1000
        seccompProfile:
          type: RuntimeDefault
      containers:
        # KubeRay fills in the `ray job submit` command and the dashboard address.
        - name: ray-job-submitter
          image: gustwind:0.1.0
          imagePullPolicy: IfNotPresent
          resources:
            requests:
              cpu: 200m
              memory: 512Mi
            limits:
              cpu: "1"
              memory: 1Gi
          securityContext:
            allowPrivilegeEscalation: false
            privileged: false
            capabilities:
              drop: ["ALL"]
