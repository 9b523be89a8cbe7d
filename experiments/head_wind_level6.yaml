# Issue 26 item 3, a probe: can this robot walk head-on into level-6 wind at all? The every-wind
# runs walk levels 5-6 in no test head-on or with the wind behind (the committed level-6
# curriculum policy walks level 6 only in its own crosswind, 5/5, and 0/5 head-on), and a
# leaning PD stand falls head-on within 0.5 s at levels 5 and 6. Here one CrossQ trial meets
# only head wind (wind_direction_rad pi, no wander), grown 2 -> 6 by a curriculum, and is
# tested at levels 4-6 head-on: if a specialist cannot walk there, one policy for every wind
# cannot either, and issue 26's goal is out of this robot's reach head-on.
# Time: 120k env steps (60k at level 6), about 35 min on both cores.
#   .venv/bin/gustwind train experiments/head_wind_level6.yaml --local --seed 0 \
#       --storage runs/ray --tracking-uri sqlite:///runs/mlflow.db
name: head_wind_level6
description: CrossQ in head wind only (wind against the walk), the level grown 2 -> 6 by a curriculum, tested at levels 4-6 head-on (mathworks, 120k env steps, both cores); a probe of whether level 6 head-on can be walked.

env:
  wind_levels: [2]                 # the curriculum's first level (the trial's name); the evaluation names its own
  reward: reshaped
  settings:
    profile: mathworks
    wind_direction_rad: 3.1416     # head wind: blowing against the walk (+x is forward)
  wind_curriculum:
    - [0, 2]
    - [15000, 3]
    - [30000, 4]
    - [45000, 5]
    - [60000, 6]

algorithms:
  - name: crossq
    settings:
      critic_hiddens: [128, 128]
      actor_hiddens: [256, 256]
      train_batch_size: 128
      updates_per_step: 1.0
      policy_average_tau: 0.001
      async_sampling: true
    env_runners:
      num_env_runners: 1
      num_cpus_per_env_runner: 1

seeds: [0, 1, 2]

budget:
  env_steps: 120000
  iteration_env_steps: 1000

resources:
  num_cpus_for_main_process: 1
  max_concurrent_trials: 1
  local_num_cpus: 2

checkpoint:
  every_iterations: 10
  test_every_iterations: 5
  best: true
  select: test
  test_episodes: 2
  test_wind_levels: [4, 5, 6]
  test_workers: 2

evaluation:
  episodes: 10
  wind_levels: [0, 3, 4, 5, 6, 7]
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
  checkpoint: {every_iterations: 1, test_every_iterations: null, test_episodes: 1}
  evaluation: {episodes: 1, wind_levels: null}
