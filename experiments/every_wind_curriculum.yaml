# Issue 26 item 3 with the fast learner and a curriculum that keeps the low levels in the mix:
# every_wind_fast.yaml's CrossQ (fast_walk.yaml's, one trial on both cores) and its four wind
# directions that wander, but the levels the episodes draw from grow: Beaufort 0-3 first (the
# every-wind policy walks there by 60-90k env steps), then 4, 5 and 6 join, each newest level
# drawn twice as often as an older one while it is new, to 300k env steps. The deterministic
# policy is an average of the policy's weights (policy_average_tau 0.001), which kept
# fast_walk.yaml's walk from test to test where the policy itself came and went. Every periodic
# checkpoint (10k env steps) is tested on 3 deterministic episodes at each level 0-6, the best
# kept by the walked share first (select: test). The goal: the chosen policy walks >= 9/10 at
# each of levels 0-6 and in each of the four directions, in 3 of 3 seeds;
# `gustwind evaluate POLICY --robustness` draws that map.
# Time: 300k env steps at about 120 env steps/s on both cores, about 45 minutes a seed.
#   .venv/bin/gustwind train experiments/every_wind_curriculum.yaml --local --seed 0 \
#       --storage runs/ray --tracking-uri sqlite:///runs/mlflow.db
name: every_wind_curriculum
description: CrossQ (fast_walk.yaml's, its policy averaged) in every wind, the levels drawn per episode growing 0-3 -> 0-6 from four wandering directions (mathworks, 3 seeds, 300k env steps, both cores).

env:
  wind_levels: [3]                 # the trial's name and its evaluation's level; episodes draw theirs
  reward: reshaped
  settings:
    profile: mathworks
    episode_wind_directions_rad: [0.0, 1.5708, 3.1416, -1.5708]
    wind_direction_sigma_rad: 0.3
  wind_curriculum:
    - [0, [0, 1, 2, 3]]
    - [60000, [0, 1, 2, 3, 4, 4]]
    - [100000, [0, 1, 2, 3, 4, 5, 5]]
    - [140000, [0, 1, 2, 3, 4, 5, 6, 6]]

algorithms:
  - name: crossq
    settings:
      critic_hiddens: [128, 128]
      actor_hiddens: [256, 256]
      train_batch_size: 128
      updates_per_step: 1.0
      policy_average_tau: 0.001     # the averaged policy is the one tested and kept (steady: docs/crossq.md)
      async_sampling: true
    env_runners:
      num_env_runners: 1
      num_cpus_per_env_runner: 1

seeds: [0, 1, 2]

budget:
  env_steps: 300000
  iteration_env_steps: 1000

resources:
  num_cpus_for_main_process: 1
  max_concurrent_trials: 1
  local_num_cpus: 2

checkpoint:
  every_iterations: 10
  best: true
  select: test
  test_episodes: 3
  test_workers: 2

evaluation:
  episodes: 10
  wind_levels: [0, 1, 2, 3, 4, 5, 6, 7]
  video: false

tracking:
  log_per_episode: true

smoke:
  seeds: [0]
  budget: {env_steps: 300, iteration_env_steps: 100}
  algorithms:
    - name: crossq
      settings: {critic_hiddens: [32, 32], actor_hiddens: [32, 32], train_batch_size: 32,
                 num_steps_sampled_before_learning_starts: 100, async_sampling: true}
      env_runners: {num_env_runners: 1, num_cpus_per_env_runner: 1}
  checkpoint: {every_iterations: 1, test_episodes: 1}
  evaluation: {episodes: 1, wind_levels: null}
