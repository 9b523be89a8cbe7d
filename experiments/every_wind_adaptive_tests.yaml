# Issue 26 item 3: every_wind_adaptive_steps.yaml with the tests as the score
# (env.wind_adaptive_score: tests). Counting training falls kept the mastered levels 0-3 at
# a third to two thirds of falls (exploration), so their weights never dropped and levels 5-6
# got 11-37 % and 5-22 % of the env steps. Here a level's score is the share of its last
# checkpoint test's deterministic episodes (four directions) that did not walk: a level the
# policy walks in every direction drops to the floor weight (0.1), and the env steps go to the
# levels it does not walk yet. Everything else is every_wind_adaptive_steps.yaml's (the same
# seeds: a side-by-side comparison).
# Time: 300k env steps, about an hour a seed on both cores.
#   .venv/bin/gustwind train experiments/every_wind_adaptive_tests.yaml --local --seed 0 \
#       --storage runs/ray --tracking-uri sqlite:///runs/mlflow.db
name: every_wind_adaptive_tests
description: every_wind_adaptive_steps.yaml with the last checkpoint test as each level's score (env.wind_adaptive_score tests); CrossQ in every wind, levels growing 0-3 -> 0-6, four wandering directions (mathworks, 3 seeds, 300k env steps, both cores).

env:
  wind_levels: [3]                 # the trial's name and its evaluation's level; episodes draw theirs
  reward: reshaped
  settings:
    profile: mathworks
    episode_wind_directions_rad: [0.0, 1.5708, 3.1416, -1.5708]
    wind_direction_sigma_rad: 0.3
  wind_adaptive: true             # the levels it falls in get the draws (gustrun/adaptive_wind.py)
  wind_adaptive_share: env_steps  # ... and the env steps: short (falling) episodes drawn more often
  wind_adaptive_score: tests      # a level's score: its last checkpoint test's episodes that did not walk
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
  test_episodes: 1
  test_wind_directions: [to_left, to_right, head, tail]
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
