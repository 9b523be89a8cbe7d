# Settings every Ray pod reads through envFrom: where the jobs log their MLflow runs.
# Nothing secret belongs here; the Ray auth token lives in the Secret KubeRay creates for
# authOptions.mode=token (raycluster.yaml), never in a manifest.
apiVersion: v1
kind: ConfigMap
metadata:
  name: gustwind-config
  labels:
    app.kubernetes.io/part-of: gustwind
data:
  # The in-cluster MLflow tracking server of mlflow.yaml (Service "mlflow", port 5000).
  MLFLOW_TRACKING_URI: "http://mlflow:5000"
  # Ray workers are CPU-bound env runners; one BLAS/torch thread each avoids oversubscribing
  # the pod's CPU limit.
  OMP_NUM_THREADS: "1"
