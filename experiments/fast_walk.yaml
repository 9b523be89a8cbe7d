# Issue 27 item 3, the candidate fast recipe: CrossQ (batch renormalisation in the critics, no
# target networks; algos/crossq) on the default mathworks profile at wind level 3 with the
# reshaped reward, one trial on both cores (the env runner samples while the learner
# updates), the policy tested on 10 deterministic episodes after every iteration (1k env
# steps; two episodes at a time, the second on the env runner's core, idle while the learner
# waits; a checkpoint is written every 5k and at each test that scores best so far); the goal
# is a first checkpoint walking >= 8/10 at a median of <= 30k env steps and <= 5 minutes.
# The tested and kept policy is an average of the policy's weights (policy_average_tau 0.001,
# issue 26 item 2): with it 45 of the 47 tests after the first walk (to 40k) walked too, in
# 3 of 3 seeds; without it 17 of 41 (docs/crossq.md, "An averaged policy keeps the walk").
# Probe one seed first (docs/crossq.md, "Probes"), e.g.:
#   nice -n 19 .venv/bin/gustwind train experiments/fast_walk.yaml --local --seed 0 \
#       --storage runs/ray --tracking-uri sqlite:///runs/mlflow.db
#   .venv/bin/gustwind report fast_walk --tracking-uri sqlite:///runs/mlflow.db   # first walks
# A width or UTD probe is a --set, e.g. --set algorithms[0].settings.critic_hiddens=[256,256]
# or --set algorithms[0].settings.updates_per_step=2.
name: fast_walk
description: CrossQ (128-128 critics with batch renorm, batch 128, UTD 1, its policy averaged) at wind level 3 on the mathworks profile, both cores, tested after every 1k env steps, 40k env steps, 3 seeds.

env:
  wind_levels: [3]
  reward: reshaped
  settings:
    profile: mathworks            # the default, named so the grid means the same robot later

algorithms:
  - name: crossq
    settings:
      critic_hiddens: [128, 128]  # sized for a CPU (the paper's 2048, sb3-contrib's 1024; docs/crossq.md, probes)
      actor_hiddens: [256, 256]
      train_batch_size: 128
      updates_per_step: 1.0
      policy_average_tau: 0.001   # the averaged policy is the one tested, kept and exported
      async_sampling: true        # sample on the env runner's core while the learner updates
    env_runners:
      num_env_runners: 1
      num_cpus_per_env_runner: 1

seeds: [0, 1, 2]

budget:
  env_steps: 40000                # the first walks come at 22-31k; a trial takes 8-9 minutes
  iteration_env_steps: 1000

resources:
  num_cpus_for_main_process: 1    # the learner; the env runner has the other core
  max_concurrent_trials: 1
  local_num_cpus: 2

checkpoint:
  every_iterations: 5             # 5k env steps: what --resume restarts from
  test_every_iterations: 1        # a test after every iteration, saved only when best so far
  test_workers: 2                 # its episodes two at a time: here and on the env runner's core
  best: true
  select: test
  test_episodes: 10
  test_stop_below: 0.8              # a test stops at its 3rd episode that does not walk (>= 8/10 is decided exactly)

evaluation:
  episodes: 10
  video: false

tracking:
  log_per_episode: true

# `--smoke`: the same trial on a budget that runs in a minute (a few updates, one test).
smoke:
  seeds: [0]
  budget: {env_steps: 300, iteration_env_steps: 100}
  algorithms:
    - name: crossq
      settings: {critic_hiddens: [32, 32], actor_hiddens: [32, 32], train_batch_size: 32,
                 num_steps_sampled_before_learning_starts: 100, async_sampling: true,
                 policy_average_tau: 0.001}
      env_runners: {num_env_runners: 1, num_cpus_per_env_runner: 1}
  checkpoint: {every_iterations: 1, test_episodes: 1}
  evaluation: {episodes: 1}
