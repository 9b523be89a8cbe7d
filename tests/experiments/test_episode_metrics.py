"""The episode-facts callback counts whole episodes across RLlib's episode chunks."""
import gymnasium as gym
import numpy as np

from algos import metrics as M
from algos.episode_metrics import EPISODE_FACTS, FACT_LENGTH, FACT_RETURN, EpisodeMetricsCallback
from gustrun.trainable import _facts

EPISODE_STEPS = 7


class CountingEnv(gym.Env):
    """Reward t at step t, episode of 7 steps ending in a 'fall'; infos like gustwind's."""

    def __init__(self, config=None):
        self.observation_space = gym.spaces.Box(-1, 1, (2,), np.float32)
        self.action_space = gym.spaces.Box(-1, 1, (1,), np.float32)

    def reset(self, *, seed=None, options=None):
        self.t = 0
        return np.zeros(2, np.float32), {"reward/step": 0.0, "distance_m": 0.0, "wind_force_n": 0.0}

    def step(self, action):
        self.t += 1
        info = {"reward/step": float(self.t), "reward/alive": 0.5, "distance_m": 0.1 * self.t,
                "fell": self.t == EPISODE_STEPS, "wind_force_n": 0.2,
                "lateral_deviation_m": -0.01 * self.t if self.t < 4 else 0.0}
        return np.zeros(2, np.float32), float(self.t) + 0.5, self.t >= EPISODE_STEPS, False, info


def test_episodes_longer_than_a_fragment_are_counted_whole():
    from ray.rllib.algorithms.ppo import PPOConfig
    from ray.rllib.env.single_agent_env_runner import SingleAgentEnvRunner

    config = (PPOConfig().environment(CountingEnv)
              .env_runners(num_env_runners=0, rollout_fragment_length=3)
              .callbacks(callbacks_class=[EpisodeMetricsCallback]))
    runner = SingleAgentEnvRunner(config=config)
    terms, facts = [], []
    for _ in range(10):  # 30 steps: 4 whole episodes, each cut into 3-step chunks
        runner.sample(num_timesteps=3, random_actions=True)
        m = runner.get_metrics()
        facts += _facts(m.get(EPISODE_FACTS).peek() if m.get(EPISODE_FACTS) else None)
        key = M.EPISODE_REWARD_TERM_PREFIX + "step"
        if key in m and np.isfinite(m[key].peek()):
            terms.append(m[key].peek())
    runner.stop()
    expected_return = sum(range(1, EPISODE_STEPS + 1)) + 0.5 * EPISODE_STEPS
    # per-term sums cover every step exactly once (no chunk's first info counted twice)
    assert np.allclose(terms, sum(range(1, EPISODE_STEPS + 1)))
    assert len(facts) == 4
    for f in facts:
        assert f[FACT_RETURN] == expected_return and f[FACT_LENGTH] == EPISODE_STEPS
        assert f[M.EPISODE_REWARD_TERM_PREFIX + "step"] == sum(range(1, EPISODE_STEPS + 1))
        assert f[M.EPISODE_REWARD_TERM_PREFIX + "alive"] == 0.5 * EPISODE_STEPS
        assert f[M.EPISODE_FELL] == 1.0 and np.isclose(f[M.EPISODE_WIND_FORCE_N], 0.2)
        assert np.isclose(f[M.EPISODE_DISTANCE_M], 0.1 * EPISODE_STEPS)
        # the largest offset from the path, either side, over the whole episode (step 3's)
        assert np.isclose(f[M.EPISODE_MAX_ABS_Y_M], 0.03)


def test_facts_reads_rllib_item_series_of_dicts():
    assert _facts([{"a": 1}, {"b": 2}]) == [{"a": 1}, {"b": 2}]
    assert _facts({"a": 1}) == [{"a": 1}]  # RLlib unwraps a single item
    assert _facts(float("nan")) == [] and _facts(None) == []

