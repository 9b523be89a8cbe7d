# Ray cluster launcher config for AWS:  ray up cluster/aws.yaml  (run from the repository root)
# See docs/cluster.md for the whole workflow (ray up, ray job submit, ray down).
#
# Node types:
#   head        runs GCS, the dashboard/job server and the experiment's driver (`gustwind
#               train`); it advertises 0 CPUs so env runners and learners go to workers.
#   cpu_worker  env runners: PyBullet is single-threaded, so one env runner per vCPU.
#   gpu_worker  optional learners (num_gpus_per_learner > 0 in the experiment YAML); min 0,
#               started by the autoscaler only when a trial asks for a GPU.
#
# Storage: trials run and checkpoint on the workers, so `gustwind train` needs --storage that
# every node sees: an S3 bucket, e.g. `--storage s3://YOUR-BUCKET/gustwind`. Give the nodes
# write access to it with an instance profile (node_config: IamInstanceProfile: {Arn: ...}
# on head and workers; Ray's default profile ray-autoscaler-v1 has none for your bucket).
# gustwind checks before any trial that every node sees the storage.
# Auth: every Ray process of the cluster runs with RAY_AUTH_MODE=token (docker run_options
# below put it in each container's environment, and every ray command sets it again), and
# they all read one token, ~/.ray/auth_token, which file_mounts copies from the machine you
# run `ray up` on (create it once with `RAY_AUTH_MODE=token ray get-auth-token --generate`).
cluster_name: gustwind

# Total worker nodes over all types; the autoscaler stays within each type's bounds.
max_workers: 10
upscaling_speed: 1.0
idle_timeout_minutes: 5

provider:
  type: aws
  region: us-west-2
  # Terminate (not stop) idle workers so a restarted cluster never finds stale code.
  cache_stopped_nodes: false

auth:
  ssh_user: ubuntu

# Ray's images carry Ray 2.60.1 and Python 3.11; the project installs on top of them
# (setup_commands). Nodes use Ray's default AMI for the region (Docker preinstalled).
docker:
  image: rayproject/ray:2.60.1-py311-cpu
  worker_image: rayproject/ray:2.60.1-py311-cpu
  container_name: gustwind_ray
  pull_before_run: true
  run_options:
    - --ulimit nofile=65536:65536
    - --env RAY_AUTH_MODE=token
    - --shm-size=4g

head_node_type: head
available_node_types:
  head:
    resources: {"CPU": 0}
    node_config:
      InstanceType: m6i.xlarge
      BlockDeviceMappings:
        - DeviceName: /dev/sda1
          Ebs:
            VolumeSize: 100
  cpu_worker:
    min_workers: 1
    max_workers: 8
    resources: {"CPU": 16}
    node_config:
      InstanceType: c6i.4xlarge
      BlockDeviceMappings:
        - DeviceName: /dev/sda1
          Ebs:
            VolumeSize: 100
  gpu_worker:
    min_workers: 0
    max_workers: 2
    resources: {"CPU": 4, "GPU": 1}
    node_config:
      InstanceType: g5.xlarge
      BlockDeviceMappings:
        - DeviceName: /dev/sda1
          Ebs:
            VolumeSize: 150
    docker:
      worker_image: rayproject/ray:2.60.1-py311-gpu
      worker_run_options: ["--gpus all"]

# The project (this repository) and the cluster's auth token, copied to every node.
file_mounts:
  "~/gustwind": "."
  "~/.ray/auth_token": "~/.ray/auth_token"
rsync_exclude:
  - ".git"
  - ".venv"
  - "**/__pycache__"
  - "mlflow.db"
  - "mlruns"
  - "mlartifacts"
  - "ray_results"
  - "runs"
cluster_synced_files: []
file_mounts_sync_continuously: false

initialization_commands: []
# Installs the project with the same torch pin as the development venv. The CPU image gets
# PyPI's torch; on the GPU image the same wheel brings CUDA.
setup_commands:
  - pip install -q "torch==2.13.0"
  - pip install -q -e ~/gustwind
  - python -c "import gustwind, algos, gustrun, ray; assert ray.__version__ == '2.60.1'"
head_setup_commands:
  - pip install -q "boto3>=1.4.8"
worker_setup_commands: []

# `ray stop` here acts on the cluster's own dedicated VMs (restart on `ray up` re-runs).
head_start_ray_commands:
  - RAY_AUTH_MODE=token ray stop
  - ulimit -n 65536; RAY_AUTH_MODE=token ray start --head --port=6379 --object-manager-port=8076 --autoscaling-config=~/ray_bootstrap_config.yaml --dashboard-host=0.0.0.0
worker_start_ray_commands:
  - RAY_AUTH_MODE=token ray stop
  - ulimit -n 65536; RAY_AUTH_MODE=token ray start --address=$RAY_HEAD_IP:6379 --object-manager-port=8076
