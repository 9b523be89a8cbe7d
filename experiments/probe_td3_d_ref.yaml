# Issue 13 probe: variant D with TD3's three changes (as probe_td3_d.yaml) and the reference
# TD3's hyperparameters (SB3 TD3 that walked on this env, reference facts, Peers): Gaussian
# exploration 0.1 per step, gamma 0.98, lr 7e-4, batch 100, 5,000 warm-up steps, no L2, no
# gradient clip. HER (bonus 0.1) and adaptive exploration stay on (variant D). MathWorks'
# joint regime (3 N m, 1 N m s/rad), joint-acceleration unit 300.
#   nice -n 19 .venv/bin/gustwind train experiments/probe_td3_d_ref.yaml --local \
#       --storage runs/ray --tracking-uri sqlite:///runs/mlflow.db
name: probe_td3_d_ref
description: Variant D + TD3 switches + the reference TD3 hyperparameters (Gaussian 0.1, gamma 0.98, lr 7e-4, batch 100, 5000 warm-up, no L2, no clip); HER bonus 0.1.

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
