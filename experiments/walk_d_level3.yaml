# Issue 7, first step: does DDPG variant D (reshaped reward + adaptive exploration + HER)
# learn to walk at wind level 3 on this robot, with the paper's / MathWorks' settings?
#   nice -n 19 .venv/bin/gustwind train experiments/walk_d_level3.yaml --local \
#       --storage runs/ray --tracking-uri sqlite:///runs/mlflow.db
# One seed, one trial, one CPU (the machine's 2 cores are shared). Findings: docs/results/log/PROGRESS.md.
name: walk_d_level3
description: DDPG variant D at wind level 3, paper settings, env defaults (0.45 N m DC motors).

env:
  wind_levels: [3]
  reward: reshaped
  settings:                      # pinned: these runs used the unit of the time (docs/results)
    profile: geared               # these runs were on geared, the default then (docs/results)
    joint_accel_unit_rad_s2: 100.0

algorithms:
  - name: ddpg
    variants: [D]
    settings: {}                  # MathWorks/paper defaults: 400-300, lr 1e-3, batch 256, 1 update/step

seeds: [0]

budget:
  episodes: 5000                  # paper 3.4; this session stops it earlier (resume with --resume)
  iteration_env_steps: 1000       # track / checkpoint about every 1000 env steps (25 s of robot time)

env_runners:
  num_env_runners: 0              # sample in the trial's own process

resources:
  num_cpus_for_main_process: 1
  max_concurrent_trials: 1
  local_num_cpus: 1

checkpoint:
  every_iterations: 5
  best: true

evaluation:
  episodes: 10
  video: false

tracking:
  log_per_episode: true
