# Issue 7, fourth probe: walk_d_level3_acc300.yaml with one change, OU exploration sigma 0.03
# instead of MathWorks' 0.1. With 0.1 every one of the HER-0.1 run's 3,489 training episodes
# fell (its deterministic actor stood the 10 s): the buffer held no surviving experience.
# The rest of this header is walk_d_level3_acc300.yaml's.
# Departures from walk_d_level3.yaml (the paper's settings), each measured necessary:
# - joint_accel_unit_rad_s2 300 instead of 100 (the paper gives the 0.03 weight, not the
#   unit): with 100 rad/s^2 the scripted stepping gait (gustwind.sanity) pays 9-64 an
#   episode in joint-acceleration penalty, as much as or more than its forward reward, so
#   standing still (40) out-earns every stepping gait we ran; with 300 it pays 1-7 while
#   uniform random actions still lose ~0.25 a step, 2.5x the survival bonus
#   (scripts/probe_gait_speed.py, docs/results/README.md);
# - her_bonus 0.1 instead of 10 (docs/results/log/PROGRESS.md, sections 2-4: 10 pays a dive);
# - train_batch_size 64 (Lillicrap et al.'s DDPG) instead of 256: 1.8x the env steps an
#   hour on this machine.
#   nice -n 19 .venv/bin/gustwind train experiments/walk_d_level3_acc300_sigma003.yaml --local \
#       --storage runs/ray --tracking-uri sqlite:///runs/mlflow.db
name: walk_d_level3_acc300_sigma003
description: As walk_d_level3_acc300, with OU exploration sigma 0.03 instead of 0.1.

env:
  wind_levels: [3]
  reward: reshaped
  settings:
    profile: geared               # these runs were on geared, the default then (docs/results)
    joint_accel_unit_rad_s2: 300.0

algorithms:
  - name: ddpg
    variants: [D]
    settings:
      her_bonus: 0.1
      train_batch_size: 64
      ou_sigma: 0.03              # MathWorks 0.1: with it every training episode fell

seeds: [0]

budget:
  env_steps: 600000
  iteration_env_steps: 2000

env_runners:
  num_env_runners: 0

resources:
  num_cpus_for_main_process: 1
  max_concurrent_trials: 1
  local_num_cpus: 1

checkpoint:
  every_iterations: 5
  best: true

evaluation:
  episodes: 10
  wind_levels: [3, 4, 5, 6]
  video: true

tracking:
  log_per_episode: true
