# Issue 26 item 2 with the fast learner: does training keep the walk? fast_walk.yaml's CrossQ
# (128-128 batch-renorm critics, 256-256 actor, batch 128, UTD 1, its policy averaged with
# policy_average_tau 0.001) against the steadiness candidates, each that recipe with one change:
#   ema        the recipe itself: the averaged policy (a time constant of 1,000 policy steps,
#              3,000 updates) is the deterministic policy that is tested and exported;
#   lrdecay    the policy's and critics' learning rates fall linearly to 0.1 of theirs by 150k;
#   batch256   batch 256 instead of 128;
#   layernorm  LayerNorm before every ReLU of the critics, beside batch renorm (DroQ, BRO);
#   actorplain no batch renorm in the policy net (the critics keep theirs): the deterministic
#              policy's output then does not ride on running statistics that follow the last
#              ~100 batches (momentum 0.01).
# The average changes no training step, so every trial tests its online policy too, at the
# same checkpoints on the same episodes (checkpoint.test_online_policy): each trial measures
# its change with and without the average (the report's "(online policy)" rows; ema's online
# rows are the recipe without the average).
# The mathworks profile, level 3, 3 seeds, 150k env steps. Every periodic checkpoint (10k env
# steps) is tested on 10 deterministic episodes (stopping at the third that does not walk, so
# >= 8/10 is decided exactly). The steadiness figure is the report's "later walk"
# (checkpoint_tests.md): of the checkpoints after the first one that walks >= 8/10, the share
# that walk >= 8/10 too; the goal is >= 90 % in 3 of 3 seeds ("steady seeds").
# Two trials at a time, one core each, sampling in the learner's process (a grid's cores go
# further that way than one trial on two). About 36-40 min a trial on a core beside another:
#   nice -n 19 .venv/bin/gustwind train experiments/steady_walk_fast.yaml --local \
#       --only method=lrdecay,batch256 --storage runs/ray --tracking-uri sqlite:///runs/mlflow.db
#   .venv/bin/gustwind report steady_walk_fast --all-grids --tracking-uri sqlite:///runs/mlflow.db
name: steady_walk_fast
description: fast_walk.yaml's CrossQ against four steadiness candidates, one change each, each with and without its averaged policy (mathworks, level 3, 3 seeds, 150k env steps, checkpoints tested every 10k).

env:
  wind_levels: [3]
  reward: reshaped
  settings:
    profile: mathworks

algorithms:
  - name: crossq
    label: ema
    settings: &recipe
      critic_hiddens: [128, 128]
      actor_hiddens: [256, 256]
      train_batch_size: 128
      updates_per_step: 1.0
      policy_average_tau: 0.001
  - name: crossq
    label: lrdecay
    settings: {<<: *recipe, lr_decay_env_steps: 150000, lr_final_fraction: 0.1}
  - name: crossq
    label: batch256
    settings: {<<: *recipe, train_batch_size: 256}
  - name: crossq
    label: layernorm
    settings: {<<: *recipe, critic_layer_norm: true}
  - name: crossq
    label: actorplain
    settings: {<<: *recipe, actor_batch_renorm: false}

seeds: [0, 1, 2]

budget:
  env_steps: 150000
  iteration_env_steps: 1000

env_runners:
  num_env_runners: 0

resources:
  num_cpus_for_main_process: 1
  max_concurrent_trials: 2
  local_num_cpus: 2

checkpoint:
  every_iterations: 10
  best: true
  select: test
  test_episodes: 10
  test_stop_below: 0.8
  test_online_policy: true        # the online policy too, at the same checkpoints

evaluation:
  episodes: 10
  video: false

tracking:
  log_per_episode: true

# `--smoke`: one trial per method on a budget that runs in a minute or two.
smoke:
  seeds: [0]
  budget: {env_steps: 200, iteration_env_steps: 100}
  checkpoint: {every_iterations: 1, test_episodes: 1}
  evaluation: {episodes: 1}
