# Issue 26 item 2, "training keeps the walk": the walking recipe (variant D with
# compare_walking.yaml's DDPG settings) against the steadiness candidates, each the recipe
# with one change: LayerNorm critics (DroQ, BRO), an averaged actor as the deterministic
# policy (EMA, tau 0.001: a time constant of about 1,000 actor steps), learning rates decaying
# linearly to 0.1 of theirs by 150k env steps, batch 256 instead of 100, and the recipe without
# TD3's target smoothing and delay (the ablation found them optional, ablate_recipe.yaml).
# The mathworks profile, level 3, 3 seeds, 150k env steps; every periodic checkpoint (10k
# env steps) tested on 10 deterministic episodes. The steadiness figure is the report's
# "Later walk" (checkpoint_tests.md): of the checkpoints after the first one that walks
# >= 8/10, the share that walk >= 8/10 too; the goal is >= 90 % in 3 of 3 seeds.
# Core-hours: 18 trials x 150k env steps at about 60-90 env steps/s on a quiet core = 8-12.
#   nice -n 19 .venv/bin/gustwind train experiments/steady_walk.yaml --local \
#       --only method=recipe-D,layernorm-D --set resources.max_concurrent_trials=2 \
#       --set resources.local_num_cpus=2 --storage runs/ray --tracking-uri sqlite:///runs/mlflow.db
#   .venv/bin/gustwind report steady_walk --tracking-uri sqlite:///runs/mlflow.db
name: steady_walk
description: The walking recipe (D) against five steadiness candidates, one change each (mathworks, level 3, 3 seeds, 150k env steps, checkpoints tested every 10k).

env:
  wind_levels: [3]
  reward: reshaped
  settings:
    profile: mathworks

algorithms:
  - name: ddpg
    label: recipe
    variants: [D]
    settings: &recipe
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
  - name: ddpg
    label: layernorm
    variants: [D]
    settings: {<<: *recipe, critic_layer_norm: true}
  - name: ddpg
    label: ema
    variants: [D]
    settings: {<<: *recipe, policy_average_tau: 0.001}
  - name: ddpg
    label: lrdecay
    variants: [D]
    settings: {<<: *recipe, lr_decay_env_steps: 150000, lr_final_fraction: 0.1}
  - name: ddpg
    label: batch256
    variants: [D]
    settings: {<<: *recipe, train_batch_size: 256}
  - name: ddpg
    label: nosmoothdelay
    variants: [D]
    settings: {<<: *recipe, target_policy_noise: 0.0, policy_delay: 1}

seeds: [0, 1, 2]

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
  select: test
  test_episodes: 10
  test_stop_below: 0.8            # a test stops at its 3rd non-walking episode: the >= 8/10 verdict is exact

evaluation:
  episodes: 10
  wind_levels: [0, 3, 5]
  video: false

tracking:
  log_per_episode: true

# `--smoke`: the same eighteen trials on a budget that runs in minutes (no update is made).
smoke:
  seeds: [0]
  budget: {env_steps: 200, iteration_env_steps: 100}
  checkpoint: {every_iterations: 1, test_episodes: 1}
  evaluation: {episodes: 1, wind_levels: null}
