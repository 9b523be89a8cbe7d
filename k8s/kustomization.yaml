# kubectl apply -k k8s/   (after the KubeRay operator is installed in the cluster)
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
namespace: gustwind
labels:
  - pairs:
      app.kubernetes.io/managed-by: kustomize
resources:
  - namespace.yaml
  - config.yaml
  - mlflow.yaml
  - storage.yaml
  - raycluster.yaml
  - rayjob.yaml
# Point the manifests at the registry the image was pushed to, e.g.
#   kustomize edit set image gustwind=registry.example/gustwind:0.1.0
images:
  - name: gustwind
    newTag: 0.1.0
