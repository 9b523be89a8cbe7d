# Issue 13 probe: variant D with TD3's three changes to DDPG (twin critics, target-policy
# smoothing 0.2 clipped at 0.5, actor and targets every 2nd update), D's settings otherwise
# (OU sigma 0.1, gamma 0.99, lr 1e-3, L2 and gradient clip of MathWorks, her_bonus 0.1,
# batch 64), on MathWorks' joint regime (3 N m, 1 N m s/rad) with the joint-acceleration
# unit at 300: the env on which SB3's TD3 walked (reference facts, Peers).
#   nice -n 19 .venv/bin/gustwind train experiments/probe_td3_d.yaml --local \
#       --storage runs/ray --tracking-uri sqlite:///runs/mlflow.db
name: probe_td3_d
description: Variant D + twin_q, target_policy_noise 0.2, policy_delay 2; D's settings otherwise; MathWorks joint regime.

env:
  wind_levels: [3]
  reward: reshaped
  settings:
    profile: geared               # these runs were on geared, the default then (docs/results)
    max_torque_nm: 3.0
    no_load_speed_rad_s: 3.0
    joint_accel_unit_rad_s2: 300.0

algorithms:
  - name: ddpg
    variants: [D]
    settings:
      her_bonus: 0.1
      train_batch_size: 64
      twin_q: true
      target_policy_noise: 0.2
      target_noise_clip: 0.5
      policy_delay: 2

seeds: [0]

budget:
  env_steps: 150000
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
  wind_levels: [3]
  video: false

tracking:
  log_per_episode: true
