"""The MLflow metric names gustwind logs: one home, so the tracker, the trial, the runner's
evaluation and the report agree (docs/experiments.md, "What is tracked").

Per episode (step = episode number): EPISODE_*. Per training iteration (step = episodes so
far): TRAIN_*, TIME_*, ENV_* (means over the iteration's episodes), REWARD_TERM_PREFIX +
term, LOSS_PREFIX + learner key, HER_RELABELED, EXPLORATION_SIGMA. After training, the best
checkpoint's test: EVAL_PREFIX + gustwind.rollout.EvaluationSummary.metrics() names, and
``eval_level_prefix(L)`` + the same for each tested wind level.
"""
from __future__ import annotations

# --- per episode ---
EPISODE_RETURN = "episode/return"
EPISODE_LENGTH = "episode/length"
EPISODE_DISTANCE_M = "episode/distance_m"
#: Where the training episodes draw their wind level (a list of levels): each one's level.
EPISODE_WIND_LEVEL = "episode/wind_level"

# --- per iteration ---
TRAIN_RETURN_MEAN_100 = "train/episode_return_mean_100"
TRAIN_RETURN_ITER_MEAN = "train/episode_return_iter_mean"
TRAIN_LENGTH_MEAN = "train/episode_length_mean"
TRAIN_EPISODES = "train/episodes"
TRAIN_ENV_STEPS = "train/env_steps"
TRAIN_FALLS = "train/falls"
TRAIN_NON_FINITE_EPISODES = "train/non_finite_episodes"
TRAIN_ITERATION = "train/iteration"
#: With env.wind_curriculum: the Beaufort level the iteration's new episodes trained at
#: (a stage of level lists: the strongest level they draw from).
TRAIN_WIND_LEVEL = "train/wind_level"
#: With env.settings_curriculum: each numeric wind setting a stage names, as the iteration's
#: new episodes trained with it (TRAIN_WIND_SETTING_PREFIX + the setting's name).
TRAIN_WIND_SETTING_PREFIX = "train/wind_setting/"
#: env.wind_adaptive: each drawn level's share of the list the training episodes draw from.
TRAIN_WIND_SHARE_PREFIX = "train/wind_share/"
#: env.wind_force_adaptive: each adapted level's force scale, as the iteration's new episodes
#: trained with it (TRAIN_WIND_FORCE_SCALE_PREFIX + "level<L>").
TRAIN_WIND_FORCE_SCALE_PREFIX = "train/wind_force_scale/"
#: env.wind_adaptive: each level's share of its recent training episodes that fell.
TRAIN_WIND_FALLS_PREFIX = "train/wind_falls/"
#: env.wind_adaptive_score: not_walking: each level's share of its recent training episodes
#: that were not stable walking.
TRAIN_WIND_NOT_WALKING_PREFIX = "train/wind_not_walking/"
#: Off-policy learners: gradient updates per env step since learning started (the
#: update-to-data ratio that ran) and, with async sampling, how many updates behind the
#: learner the sampling policy was (mean and max over the iteration's fragments).
TRAIN_UPDATES_PER_ENV_STEP = "train/updates_per_env_step"
TRAIN_POLICY_LAG_MEAN = "train/policy_lag_updates_mean"
TRAIN_POLICY_LAG_MAX = "train/policy_lag_updates_max"
TIME_ITERATION_S = "time/iteration_s"
TIME_TOTAL_S = "time/total_s"
ENV_DISTANCE_M = "env/distance_m"
ENV_FALL_RATE = "env/fall_rate"
#: The share of the iteration's training episodes that are stable walking (gustrun.evaluate.
#: WALKING applied to each, exploration and all).
ENV_WALKING_RATE = "env/walking_rate"
ENV_FLIGHT_FRACTION = "env/flight_fraction"
ENV_ALTERNATING_STEPS = "env/alternating_steps"
ENV_FORWARD_SPEED_MPS = "env/forward_speed_mps"
ENV_WIND_FORCE_N = "env/wind_force_n"
EXPLORATION_SIGMA = "explore/sigma"
HER_RELABELED = "her/relabeled_transitions"
REWARD_TERM_PREFIX = "reward_term/"
LOSS_PREFIX = "loss/"

# --- evaluation of the best checkpoint ---
#: checkpoint.select: test, at each periodic checkpoint: the test's EvaluationSummary.metrics().
CHECKPOINT_TEST_PREFIX = "checkpoint_test/"
#: checkpoint.test_online_policy: the same test of the online policy, where the tested one
#: is an average of its weights.
CHECKPOINT_TEST_ONLINE_PREFIX = "checkpoint_test_online/"
#: env.wind_force_adaptive judge tests: the deterministic policy at each adapted level's
#: current training force, beside every checkpoint test (FORCE_EDGE_TEST_PREFIX +
#: "level<L>/walking_rate", ... and "level<L>/force_scale", the scale it blew).
FORCE_EDGE_TEST_PREFIX = "force_edge_test/"
EVAL_PREFIX = "eval/"
EVAL_DISTANCE_M_MEAN = EVAL_PREFIX + "distance_m_mean"
EVAL_SURVIVAL_RATE = EVAL_PREFIX + "survival_rate"
EVAL_LEVEL_PREFIX = EVAL_PREFIX + "level"
#: Under checkpoint.select: return, the best checkpoint by test, tested as the kept one is:
#: the same names (and level<L>/ ones) under this prefix, plus train_env_steps and
#: train_episodes (when it was taken).
EVAL_TEST_CHOSEN_PREFIX = "eval_test_chosen/"


def eval_level_prefix(level: int) -> str:
    """``eval/level<L>/``: the prefix of the test at wind level L."""
    return f"{EVAL_LEVEL_PREFIX}{int(level)}/"
