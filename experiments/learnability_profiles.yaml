# Issue 11 item 5: learnability of the two dynamics profiles, side by side. Variant D with the
# recipe that walks (experiments/compare_walking.yaml's DDPG settings), 2 seeds, 150k env
# steps, wind level 3, on `mathworks` (this file) and on `geared` (the same with --set):
#   nice -n 19 .venv/bin/gustwind train experiments/learnability_profiles.yaml --local \
#       --storage runs/ray_mathworks --tracking-uri sqlite:///runs/mlflow_profiles.db
#   nice -n 19 .venv/bin/gustwind train experiments/learnability_profiles.yaml --local \
#       --set env.settings.profile=geared --storage runs/ray_geared \
#       --tracking-uri sqlite:///runs/mlflow_profiles_geared.db
#   # the deterministic tests as the checkpoints appear, then the plot:
#   .venv/bin/python scripts/watch_walking.py <trial> --out walk_<profile>_<seed>.jsonl
#   .venv/bin/python scripts/plot_probes.py --out docs/results/issue11/profiles.png \
#       "mathworks seed 0=<trial>" "geared seed 0=<trial>" ... --walking ...
name: learnability_profiles
description: Variant D (TD3 recipe) on the mathworks profile (or geared with --set), 2 seeds, 150k env steps.

env:
  wind_levels: [3]
  reward: reshaped
  settings:
    profile: mathworks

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
      random_warmup: true

seeds: [0, 1]

budget:
  env_steps: 150000
  iteration_env_steps: 2000

env_runners:
  num_env_runners: 0

resources:
  num_cpus_for_main_process: 1
  max_concurrent_trials: 2
  local_num_cpus: 2

checkpoint:
  every_iterations: 5
  best: true

evaluation:
  episodes: 10
  wind_levels: [3]
  video: false

tracking:
  log_per_episode: true
