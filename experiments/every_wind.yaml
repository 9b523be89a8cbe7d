# Issue 26 item 3, "one policy for every wind": the walking recipe (variant D with
# compare_walking.yaml's DDPG settings) trained with the wind drawn per episode: the level
# uniformly from Beaufort 0-6, the direction from tail, crosswind to +y, head and crosswind
# to -y, and wandering around the drawn direction (wind_direction_sigma_rad 0.3: about 0.55
# rad stationary spread). Every periodic checkpoint (10k env steps) is tested on 3
# deterministic episodes at each level 0-6 (the drawn levels; directions are the default
# crosswind in tests), the best kept by the walked share first (select: test). The goal:
# the chosen policy walks >= 9/10 at each of levels 0-6 and in each of the four directions,
# in 3 of 3 seeds: `gustwind evaluate POLICY --robustness` draws that map.
# Core-hours: 3 trials x 200k env steps at about 60-90 env steps/s on a quiet core = 2-3.
#   nice -n 19 .venv/bin/gustwind train experiments/every_wind.yaml --local \
#       --set resources.max_concurrent_trials=2 --set resources.local_num_cpus=2 \
#       --storage runs/ray --tracking-uri sqlite:///runs/mlflow.db
name: every_wind
description: Variant D (the walking recipe) trained with the wind drawn per episode, Beaufort 0-6 from four directions that wander (mathworks, 3 seeds, 200k env steps).

env:
  wind_levels: [3]                 # the trial's name and its evaluation's level; episodes draw theirs
  reward: reshaped
  settings:
    profile: mathworks
    episode_wind_levels: [0, 1, 2, 3, 4, 5, 6]
    episode_wind_directions_rad: [0.0, 1.5708, 3.1416, -1.5708]
    wind_direction_sigma_rad: 0.3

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

seeds: [0, 1, 2]

budget:
  env_steps: 200000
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
  select: test
  test_episodes: 3

evaluation:
  episodes: 10
  wind_levels: [0, 1, 2, 3, 4, 5, 6, 7]
  video: false

tracking:
  log_per_episode: true

# `--smoke`: one trial on a budget that runs in a minute (no update is made).
smoke:
  seeds: [0]
  budget: {env_steps: 200, iteration_env_steps: 100}
  checkpoint: {every_iterations: 1, test_episodes: 1}
  evaluation: {episodes: 1, wind_levels: null}
