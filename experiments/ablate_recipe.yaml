# Issue 13, "find what keeps D standing": the remaining one-at-a-time ablations of the walking
# recipe. Each method is variant D with compare_walking.yaml's DDPG settings (the recipe)
# except one group of them set back to the paper's (MathWorks') value, the DDPGConfig
# defaults: OU exploration (theta 1, sigma 0.1) instead of Gaussian 0.1; gamma 0.99 instead
# of 0.98; lr 1e-3 instead of 7e-4; L2 weight decay 1e-5 / 2e-4 with a gradient clip of 1
# instead of neither; batch 256 instead of 100; learning from 1,000 env steps instead of
# 5,000 (the uniform random warm-up stays, as long as learning has not started); `paperhp`
# sets all six back at once. `recipe-D` is the control. TD3's three changes, the concat critic and the random warm-up stay in every
# method but the last five, which take TD3's changes out, each alone and all together, or keep
# only the twin critics (section 0.6 of docs/results/README.md measured that D does not step without the concat
# critic and the warm-up; section 0.1, that TD3's changes alone do not make it step).
# her_bonus 0 against 0.1 is compare_walking's B against D (section 0.9).
# The mathworks profile, level 3, seed 0 (the seed of the reference learner), 100k env steps
# (with the recipe D first walked 8/10 at 55-70k in 3 of 3 seeds, sections 0.6 and 0.8).
# Every periodic checkpoint (10k env steps) is tested on 10 deterministic episodes at level 3
# (checkpoint_test/walking_rate in MLflow): "walks" is the first checkpoint at 0.8 or more.
# Core-hours: 19 trials x 100k env steps / 90 env steps/s = about 5.9 (batch 256 is slower).
#   nice -n 19 .venv/bin/gustwind train experiments/ablate_recipe.yaml --local \
#       --only method=recipe-D,ou-D --set resources.max_concurrent_trials=2 \
#       --set resources.local_num_cpus=2 --storage runs/ray --tracking-uri sqlite:///runs/mlflow.db
name: ablate_recipe
description: The walking recipe's hyper-parameters set back to the paper's one at a time (variant D, mathworks, level 3, seed 0, 100k env steps).

env:
  wind_levels: [3]
  reward: reshaped
  settings:
    profile: mathworks

algorithms:
  - name: ddpg
    label: recipe
    variants: [D, B]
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
    label: ou
    variants: [D]
    settings: {<<: *recipe, exploration_noise: ou, ou_theta: 1.0, ou_sigma: 0.1}
  - name: ddpg
    label: gamma099
    variants: [D]
    settings: {<<: *recipe, gamma: 0.99}
  - name: ddpg
    label: lr1e3
    variants: [D]
    settings: {<<: *recipe, actor_lr: 1.0e-3, critic_lr: 1.0e-3}
  - name: ddpg
    label: l2clip
    variants: [D]
    settings: {<<: *recipe, actor_weight_decay: 1.0e-5, critic_weight_decay: 2.0e-4, grad_clip: 1.0}
  - name: ddpg
    label: batch256
    variants: [D]
    settings: {<<: *recipe, train_batch_size: 256}
  - name: ddpg
    label: start1000
    variants: [D]
    settings: {<<: *recipe, num_steps_sampled_before_learning_starts: 1000}
  # All six groups above set back to the paper's at once: whether the recipe needs any of
  # the reference's hyper-parameters, or only TD3's changes, the concat critic and the warm-up.
  - name: ddpg
    label: paperhp
    variants: [D]
    settings: {<<: *recipe, exploration_noise: ou, ou_theta: 1.0, ou_sigma: 0.1, gamma: 0.99,
               actor_lr: 1.0e-3, critic_lr: 1.0e-3, actor_weight_decay: 1.0e-5,
               critic_weight_decay: 2.0e-4, grad_clip: 1.0, train_batch_size: 256,
               num_steps_sampled_before_learning_starts: 1000}
  # TD3's three changes taken out of the recipe, each alone and all together (then the
  # update is the paper's DDPG one, with the recipe's critic, warm-up and hyper-parameters),
  # on D and on B (recipe-B is B's control).
  - name: ddpg
    label: noTD3
    variants: [D, B]
    settings: {<<: *recipe, twin_q: false, target_policy_noise: 0.0, policy_delay: 1}
  - name: ddpg
    label: notwin
    variants: [D, B]
    settings: {<<: *recipe, twin_q: false}
  - name: ddpg
    label: nosmooth
    variants: [D, B]
    settings: {<<: *recipe, target_policy_noise: 0.0}
  - name: ddpg
    label: nodelay
    variants: [D, B]
    settings: {<<: *recipe, policy_delay: 1}
  # The one TD3 change that taking out stopped D walking (notwin-D; nosmooth-D and nodelay-D
  # walked), alone: twin critics without target smoothing and with an actor step every update.
  - name: ddpg
    label: twinonly
    variants: [D, B]
    settings: {<<: *recipe, target_policy_noise: 0.0, policy_delay: 1}

seeds: [0]

budget:
  env_steps: 100000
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

evaluation:
  episodes: 10
  wind_levels: [3, 4, 5]
  video: false

tracking:
  log_per_episode: true

# `--smoke`: the same nineteen trials on a budget that runs in minutes (no update is made).
smoke:
  budget: {env_steps: 200, iteration_env_steps: 100}
  checkpoint: {every_iterations: 1, test_episodes: 1}
  evaluation: {episodes: 1, wind_levels: null}
