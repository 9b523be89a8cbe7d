# Everything gustwind runs on Kubernetes lives in one namespace (kustomization.yaml sets it on
# every resource, so the other manifests do not repeat it).
apiVersion: v1
kind: Namespace
metadata:
  name: gustwind
  labels:
    app.kubernetes.io/part-of: gustwind
