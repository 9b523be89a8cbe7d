# Issue 13 ablation of probe_td3_d_full.yaml (which walked): keep the [obs, action] concat
# critic, drop the uniform random warm-up (the warm-up acts with the Gaussian exploration
# noise, as in probe_td3_d_ref.yaml). Seed 0, 150k env steps, as the other probes.
#   nice -n 19 .venv/bin/gustwind train experiments/probe_td3_d_concat.yaml --local \
#       --storage runs/ray --tracking-uri sqlite:///runs/mlflow.db
name: probe_td3_d_concat
description: Ablation of probe_td3_d_full - the concat critic without the uniform random warm-up (Gaussian-noise warm-up as in probe_td3_d_ref).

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
      train_batch_size: 100
      exploration_noise: gaussian
      gaussian_sigma: 0.1
      gamma: 0.98
      actor_lr: 7.0e-4
      critic_lr: 7.0e-4
      actor_weight_decay: 0.0
      critic_weight_decay: 0.0
      grad_clip: null
      num_steps_sampled_before_learning_starts: 5000
      twin_q: true
      target_policy_noise: 0.2
      target_noise_clip: 0.5
      policy_delay: 2
      critic_layout: concat
      random_warmup: false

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
