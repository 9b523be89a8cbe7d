# Issue 13 item 4: beyond the paper, variant D with a wind curriculum from level 3 to 6.
# The walking recipe (compare_walking.yaml's DDPG settings) on the default (mathworks)
# profile; it walks at level 3 by 60-70k env steps (docs/results/README.md section 0.6) and
# its level-3 policy already walks at 4 and 5, so the wind grows after that: level 4 from
# 70k, 5 from 100k, 6 from 130k, and 70k env steps at level 6. The best checkpoint is tested
# at levels 3-6.
#   nice -n 19 .venv/bin/gustwind train experiments/curriculum_level6.yaml --local \
#       --storage runs/ray_curriculum --tracking-uri sqlite:///runs/mlflow_curriculum.db
# The control, level 6 from the start: --set env.wind_levels=[6] --set env.wind_curriculum=null
name: curriculum_level6
description: Variant D (TD3 recipe) with a wind curriculum 3 -> 4 -> 5 -> 6 over 200k env steps.

env:
  wind_levels: [3]
  reward: reshaped
  settings:
    profile: mathworks
  wind_curriculum: [[0, 3], [70000, 4], [100000, 5], [130000, 6]]

algorithms:
  - name: ddpg
    variants: [D]
    settings:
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

seeds: [0]

budget:
  env_steps: 200000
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

evaluation:
  episodes: 10
  wind_levels: [3, 4, 5, 6]
  video: false

tracking:
  log_per_episode: true
