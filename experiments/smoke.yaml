# The local try: every algorithm of the paper on a tiny budget, one seed, wind level 3.
# Same code path as experiments/paper.yaml (Ray Tune, MLflow, checkpoints, evaluation):
#   .venv/bin/gustwind train experiments/smoke.yaml --local
# About a minute on 2 cores; the numbers it produces say nothing about learning.
name: smoke
description: Tiny-budget run of DDPG (proposed method, variant D), SAC and A3C at wind level 3.

env:
  wind_levels: [3]
  reward: reshaped

algorithms:
  - name: ddpg
    variants: [D]                 # reshaped reward + adaptive exploration + HER
    settings:
      actor_hiddens: [32, 32]     # small nets: this checks plumbing, not learning
      critic_hiddens: [32, 32]
      train_batch_size: 32
      num_steps_sampled_before_learning_starts: 64
      updates_per_step: 0.25
      rollout_fragment_length: 25
  - name: sac
    reward: standard
    settings:
      actor_hiddens: [32, 32]
      critic_hiddens: [32, 32]
      train_batch_size: 32
      num_steps_sampled_before_learning_starts: 64
      updates_per_step: 0.25
  - name: a3c
    reward: standard
    settings:
      actor_hiddens: [32, 32]
      critic_hiddens: [32, 32]
      n_step: 10
    env_runners:
      num_env_runners: 1          # A3C samples on remote runners only
      num_cpus_per_env_runner: 0.5
    resources:
      num_cpus_for_main_process: 0.5  # runner + learner share one CPU: 2 cores run 2 trials

seeds: [0]

budget:
  episodes: 8
  iteration_env_steps: 50

env_runners:
  num_env_runners: 0              # sample in the trial's own process

resources:
  num_cpus_for_main_process: 1
  max_concurrent_trials: 2

checkpoint:
  every_iterations: 1
  test_episodes: 2               # each checkpoint's short deterministic test (select: test)
  best: true

evaluation:
  episodes: 2
  video: true

tracking:
  log_per_episode: true
