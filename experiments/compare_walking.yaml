# Issue 13 item 3: the paper's comparison at a budget where variant D walks. The six methods
# at wind level 3, 3 seeds each, on the default (mathworks) profile, the same env-step budget
# (150k: over 2x the 59-70k at which D's seeds 0 and 1 first walked 8/10 or better on it,
# docs/results/README.md section 0.6), run in the order D, B, C, A, SAC, A3C (--only
# method=...), resuming across sessions:
#   nice -n 19 .venv/bin/gustwind train experiments/compare_walking.yaml --local \
#       --only method=ddpg-D --storage runs/ray --tracking-uri sqlite:///runs/mlflow.db
#   .venv/bin/gustwind report experiments/compare_walking.yaml --all-grids \
#       --tracking-uri sqlite:///runs/mlflow.db --out docs/results/compare_walking
# Every DDPG variant gets the settings that made D walk (the paper's variants stay defined by
# their switches: A standard reward; B reshaped; C adaptive exploration + HER; D all three):
# TD3's three changes, the concat critic, a uniform random warm-up, Gaussian exploration 0.1,
# gamma 0.98, lr 7e-4, batch 100, 5,000 warm-up steps, no L2, no gradient clip, her_bonus 0.1.
# Each is a departure from the paper, stated in docs/results/README.md section 0.3.
# Core-hours (measured on this grid's trials, niced, two at a time on 2 cores: DDPG-family
# 41-94 env steps/s a trial, A3C 145-170 with its two workers, SAC 26-40):
# 12 DDPG trials x 150k / 65 = 7.7 h, 3 SAC x 150k / 33 = 3.8 h, 3 A3C 0.8 h (48 min of
# wall-clock one trial at a time): about 12 core-hours, 6 h on this 2-core machine.
name: compare_walking
description: DDPG A-D (with the TD3 recipe that walks), SAC and A3C at wind level 3 on the mathworks profile, 3 seeds, 150k env steps each.

env:
  wind_levels: [3]
  reward: reshaped                # DDPG variants set their own (A, C standard; B, D reshaped)
  settings:
    profile: mathworks            # the default, named so the grid means the same robot later

algorithms:
  - name: ddpg
    variants: [D, B, C, A]
    settings:
      her_bonus: 0.1              # used by C and D only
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
  - name: sac
    reward: standard              # "the standard SAC model" (paper Table 3)
    settings:
      train_batch_size: 100
      gamma: 0.98
      actor_lr: 7.0e-4
      critic_lr: 7.0e-4
      grad_clip: null
      num_steps_sampled_before_learning_starts: 5000
  - name: a3c
    reward: standard
    settings: {}
    env_runners:
      num_env_runners: 2          # asynchronous actor-learners
      num_cpus_per_env_runner: 0.5

seeds: [0, 1, 2]

budget:
  env_steps: 150000
  iteration_env_steps: 2000

env_runners:
  num_env_runners: 0

resources:
  num_cpus_for_main_process: 1
  max_concurrent_trials: 1
  local_num_cpus: 2               # A3C's trial holds 2 (its main process and two 0.5-CPU workers); the others 1

checkpoint:
  select: return                  # the paper's rule (3.2), for the comparison; every checkpoint is still tested
  every_iterations: 5
  best: true

evaluation:
  episodes: 10
  wind_levels: [3, 4, 5, 6]       # Figure 12
  video: false

tracking:
  log_per_episode: true
