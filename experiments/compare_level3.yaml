# Issue 7's comparison at a budget this 2-core machine allows: the paper's six methods at
# wind level 3, 3 seeds each, the same env-step budget for all (docs/results/README.md).
#   nice -n 19 .venv/bin/gustwind train experiments/compare_level3.yaml --local \
#       --storage runs/ray --tracking-uri sqlite:///runs/mlflow.db
#   .venv/bin/gustwind report experiments/compare_level3.yaml \
#       --tracking-uri sqlite:///runs/mlflow.db --out docs/results/compare_level3
# Departures from experiments/paper.yaml, each to fit the machine or measured necessary:
# - budget 12,000 env steps a trial (about 600-1,000 episodes early in training), not 5000
#   episodes: the 18 trials took 5,161 s (86 min) of training on one core here;
# - train_batch_size 64 (Lillicrap et al.'s DDPG batch) instead of MathWorks' 256: the update
#   of the 400-300 nets is most of the time; measured side by side, batch 64 ran 1.8x the
#   env steps an hour of batch 256;
# - her_bonus 0.1 (the reshaped reward's survival bonus) instead of 10: with 10 the paper's
#   rule pays a forward dive 90 and standing 10 s nothing (docs/results/log/PROGRESS.md, 2-4);
# - the best checkpoint is tested at wind levels 3-6 (Figure 12) instead of training a grid
#   per level.
name: compare_level3
description: DDPG A-D, SAC and A3C at wind level 3, 3 seeds, 12k env steps each.

env:
  wind_levels: [3]
  reward: reshaped                # DDPG variants set their own (A, C standard; B, D reshaped)
  settings:                      # pinned: these runs used the unit of the time (docs/results)
    profile: geared               # these runs were on geared, the default then (docs/results)
    joint_accel_unit_rad_s2: 100.0

algorithms:
  - name: ddpg
    variants: [A, B, C, D]
    settings:
      train_batch_size: 64
      her_bonus: 0.1              # used by C and D only
  - name: sac
    reward: standard              # "the standard SAC model" (paper Table 3)
    settings:
      train_batch_size: 64
  - name: a3c
    reward: standard
    settings: {}
    env_runners:
      num_env_runners: 2          # asynchronous actor-learners
      num_cpus_per_env_runner: 0.5

seeds: [0, 1, 2]

budget:
  env_steps: 12000
  iteration_env_steps: 1000

env_runners:
  num_env_runners: 0              # DDPG and SAC sample in the trial's own process

resources:
  num_cpus_for_main_process: 1
  max_concurrent_trials: 1
  local_num_cpus: 2               # logical: one trial at a time, on the core left free

checkpoint:
  select: return                  # the paper's rule (3.2)
  every_iterations: 2
  best: true

evaluation:
  episodes: 10
  wind_levels: [3, 4, 5, 6]       # Figure 12: the level-3 best checkpoints tested at 3-6
  video: false

tracking:
  log_per_episode: true
