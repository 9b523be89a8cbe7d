"""Metric names the algorithms report, shared by all of them and read by the tracker.

Where each lives in an RLlib result dict is part of the name's doc. Keep names stable: the
MLflow runs and the report read them.
"""

# --- exploration (DDPG, section 2.6) ---------------------------------------------------------
#: Noise scale sigma in use for the actions sampled this iteration, mean over env steps.
#: Logged by the env runners: result["env_runners"][EXPLORATION_SIGMA].
EXPLORATION_SIGMA = "exploration_sigma"

# --- modified HER (section 2.3, Algorithm 1) ------------------------------------------------
#: Transitions whose reward the HER buffer has raised by the bonus, lifetime total.
#: Logged by the algorithm: result[HER_RELABELED_TRANSITIONS].
HER_RELABELED_TRANSITIONS = "her_relabeled_transitions"

# --- per-episode env facts (logged by algos.episode_metrics for every algorithm) -------------
# In result["env_runners"], each a mean over the episodes completed in the iteration's window.
EPISODE_DISTANCE_M = "episode_distance_m"
EPISODE_FELL = "episode_fell"
#: 1.0 where the episode ended on a NaN / infinite state, reward or wind (env info NON_FINITE).
EPISODE_NON_FINITE = "episode_non_finite"
EPISODE_FLIGHT_FRACTION = "episode_flight_fraction"
EPISODE_ALTERNATING_STEPS = "episode_alternating_steps"
EPISODE_MEAN_FORWARD_SPEED_MPS = "episode_mean_forward_speed_mps"
EPISODE_WIND_FORCE_N = "episode_wind_force_n"
#: The episode's largest lateral offset from the path, m (the walking verdict's max_abs_y_m).
EPISODE_MAX_ABS_Y_M = "episode_max_abs_y_m"
#: The episode's Beaufort level (env info WIND_LEVEL; drawn per episode where the env draws).
EPISODE_WIND_LEVEL = "episode_wind_level"
#: Prefix of per-term episode reward sums: EPISODE_REWARD_TERM_PREFIX + term name.
EPISODE_REWARD_TERM_PREFIX = "episode_reward_term/"
