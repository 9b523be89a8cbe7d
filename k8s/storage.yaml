# Shared storage for Tune's trial state and checkpoints: every Ray pod mounts this volume at
# /mnt/gustwind-runs and the RayJob passes `--storage /mnt/gustwind-runs`. On a cluster of
# several pods a trial runs (and checkpoints) on a worker pod while the driver on the head
# reads the results, so the path must be the same volume everywhere: ReadWriteMany (an NFS,
# EFS, Filestore or CephFS storage class; set storageClassName to yours). gustwind train
# checks before any trial starts that every node sees it (gustrun.runner.check_storage_shared).
# A bucket works as well: drop this file and pass --storage s3://bucket/gustwind (or gs://).
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: gustwind-runs
  labels:
    app.kubernetes.io/name: gustwind-runs
    app.kubernetes.io/part-of: gustwind
spec:
  accessModes: ["ReadWriteMany"]
  resources:
    requests:
      storage: 100Gi
