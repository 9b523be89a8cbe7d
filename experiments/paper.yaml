# The paper's full grid (Zhang et al. 2024, section 3.2-3.4, Figures 6-12, Table 3):
# DDPG variants A-D, SAC and A3C, at Beaufort wind levels 3-6, 5000 episodes each, 3 seeds
# (the paper ran one run per cell; seeds give the spread). 6 methods x 4 levels x 3 seeds
# = 72 trials of ~3 h each on the paper's hardware: meant for a cluster:
#   ray job submit --working-dir . -- gustwind train experiments/paper.yaml \
#       --tracking-uri http://<mlflow-server>:5000 --storage s3://<bucket>/gustwind
# `gustwind train experiments/paper.yaml --local --smoke` runs the same grid shape on this
# machine on the `smoke:` budget (--local alone would run the full grid here).
name: paper
description: Zhang et al. 2024 - DDPG A-D, SAC, A3C at wind levels 3-6, 5000 episodes, 3 seeds.

env:
  wind_levels: [3, 4, 5, 6]
  reward: reshaped                # DDPG variants set their own (A, C standard; B, D reshaped)
  settings: {}                    # the env's defaults (gustwind/config.py, docs/env.md)

algorithms:
  - name: ddpg
    variants: [A, B, C, D]
    settings: {}                  # MathWorks' biped DDPG defaults (algos/ddpg/__init__.py)
  - name: sac
    reward: standard              # "the standard SAC model" (Table 3): no reshaping
    settings: {}
  - name: a3c
    reward: standard
    settings: {}
    env_runners:
      num_env_runners: 4          # asynchronous actor-learners

seeds: [0, 1, 2]

budget:
  episodes: 5000                  # paper 3.4: no early stopping

env_runners:
  num_env_runners: 1
  num_envs_per_env_runner: 1
  num_cpus_per_env_runner: 1

resources:
  num_cpus_for_main_process: 1
  max_concurrent_trials: null     # as many as the cluster fits

checkpoint:
  select: return                  # the paper's rule (3.2): best 100-episode training return
  every_iterations: 20
  best: true                      # paper 3.2: the best attempt is the one tested

evaluation:
  episodes: 10
  video: true

# `--smoke`: the same grid shape, small enough for a laptop in a few minutes.
smoke:
  env:
    wind_levels: [3]
  seeds: [0]
  budget:
    episodes: 5
    iteration_env_steps: 50
  env_runners:
    num_env_runners: 0
  algorithms:
    - name: ddpg
      variants: [A, B, C, D]
      settings: {actor_hiddens: [32, 32], critic_hiddens: [32, 32], train_batch_size: 32,
                 num_steps_sampled_before_learning_starts: 64, updates_per_step: 0.25,
                 rollout_fragment_length: 25}
    - name: sac
      reward: standard
      settings: {actor_hiddens: [32, 32], critic_hiddens: [32, 32], train_batch_size: 32,
                 num_steps_sampled_before_learning_starts: 64, updates_per_step: 0.25}
    - name: a3c
      reward: standard
      settings: {actor_hiddens: [32, 32], critic_hiddens: [32, 32], n_step: 10}
      env_runners: {num_env_runners: 1, num_cpus_per_env_runner: 0.5}
      resources: {num_cpus_for_main_process: 0.5}
  resources:
    max_concurrent_trials: 2
  evaluation:
    episodes: 2
