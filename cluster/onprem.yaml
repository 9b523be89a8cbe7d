# Ray cluster launcher config for your own machines (local provider):
#   ray up cluster/onprem.yaml   (run from the repository root)
# See docs/cluster.md. Requirements on every machine: sshd reachable from where you run
# `ray up`, key-based login for ssh_user, Python 3.10+ with the venv module, and the same
# CPU architecture. Replace the example host names (the reserved .example domain) below with
# your machines' addresses or host names.
#
# Storage: mount one NFS export at the same path on every machine (e.g. /mnt/gustwind-runs)
# and pass `gustwind train ... --storage /mnt/gustwind-runs`: trials checkpoint on the
# workers, and gustwind checks before any trial that every node sees the path.
# Auth: RAY_AUTH_MODE=token on every ray command below (and in the venv's activate script,
# so `ray job submit` on the head and the job's processes agree), one token file
# ~/.ray/auth_token copied from the machine you run `ray up` on (create it once with
# `RAY_AUTH_MODE=token ray get-auth-token --generate`).
cluster_name: gustwind-onprem

provider:
  type: local
  head_ip: head.gustwind.example
  worker_ips:
    - worker-1.gustwind.example
    - worker-2.gustwind.example

auth:
  ssh_user: gustwind
  ssh_private_key: ~/.ssh/id_ed25519

# A fixed set of machines: keep them all in the cluster.
min_workers: 2
max_workers: 2
upscaling_speed: 1.0
idle_timeout_minutes: 5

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
# A venv per node, outside the synced tree, with the same torch pin as the development venv.
setup_commands:
  - test -x ~/gustwind-venv/bin/python || python3 -m venv ~/gustwind-venv
  - grep -q RAY_AUTH_MODE ~/gustwind-venv/bin/activate || echo 'export RAY_AUTH_MODE=token' >> ~/gustwind-venv/bin/activate
  - ~/gustwind-venv/bin/pip install -q "torch==2.13.0"
  - ~/gustwind-venv/bin/pip install -q -e ~/gustwind
head_setup_commands: []
worker_setup_commands: []

# Stops only the Ray of these machines; do not point this config at machines where other
# people run their own Ray (`ray stop` ends every Ray process of the machine).
head_start_ray_commands:
  - RAY_AUTH_MODE=token ~/gustwind-venv/bin/ray stop
  - ulimit -n 65536; RAY_AUTH_MODE=token ~/gustwind-venv/bin/ray start --head --port=6379 --autoscaling-config=~/ray_bootstrap_config.yaml --dashboard-host=0.0.0.0
worker_start_ray_commands:
  - RAY_AUTH_MODE=token ~/gustwind-venv/bin/ray stop
  - ulimit -n 65536; RAY_AUTH_MODE=token ~/gustwind-venv/bin/ray start --address=$RAY_HEAD_IP:6379
