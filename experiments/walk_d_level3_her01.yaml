# Issue 7, second probe: variant D at wind level 3 with one departure from walk_d_level3.yaml:
# her_bonus 10 -> 0.1 (the reshaped reward's per-step survival bonus, 40 Ts/Tf).
# Why (docs/results/log/PROGRESS.md): the paper's modified HER adds +10 to every transition more
# than 20 steps before a FALL and nothing to an episode that survives the 10 s. On our reward
# (0.1 a step for staying up, 0.8 vx) that makes a forward dive that falls at step 29 worth
# 6.8 (real) + 90 (HER), while standing 10 s is worth 40 and gets no bonus: the learner of
# walk_d_level3.yaml dived. At 0.1 the bonus is the size of the survival reward it stands for.
#   nice -n 19 .venv/bin/gustwind train experiments/walk_d_level3_her01.yaml --local \
#       --storage runs/ray --tracking-uri sqlite:///runs/mlflow.db
name: walk_d_level3_her01
description: DDPG variant D at wind level 3; HER bonus 0.1 instead of 10.

env:
  wind_levels: [3]
  reward: reshaped
  settings:                      # pinned: these runs used the unit of the time (docs/results)
    profile: geared               # these runs were on geared, the default then (docs/results)
    joint_accel_unit_rad_s2: 100.0

algorithms:
  - name: ddpg
    variants: [D]
    settings:
      her_bonus: 0.1

seeds: [0]

budget:
  episodes: 5000
  iteration_env_steps: 1000

env_runners:
  num_env_runners: 0

resources:
  num_cpus_for_main_process: 1
  max_concurrent_trials: 1
  local_num_cpus: 1

checkpoint:
  every_iterations: 5
  best: true

evaluation:
  episodes: 10
  video: false

tracking:
  log_per_episode: true
