"""gustwind.rollout.evaluate_policy's early stop (checkpoint.test_stop_below): a test stops once
its walking share can no longer be reached, and never stops one that reaches it."""
import dataclasses
from pathlib import Path

import numpy as np
import pytest

from gustwind import gaits
from gustwind.env import GustyBipedEnv
from gustwind.rollout import evaluate_policy

GAIT = Path(__file__).resolve().parents[2] / "docs" / "results" / "gaits" / "mathworks.json"


def zero_policy(obs):
    return np.zeros(10, dtype=np.float32)


@pytest.mark.parametrize("episodes,share,runs", [(10, 0.8, 3), (10, 1.0, 1), (5, 0.5, 3),
                                                 (10, None, 10)])
def test_a_policy_that_never_walks_stops_at_the_first_miss_too_many(episodes, share, runs):
    summary = evaluate_policy(zero_policy, {}, wind_level=3, episodes=episodes, seed=0,
                              stop_below=share)
    assert summary.episodes == runs
    assert not any(summary.walking)
    assert summary.metrics("t/")["t/episodes"] == runs


def _committed_gait():
    """The committed mathworks gait (it walks at level 3) and its env settings."""
    config, env_kwargs = gaits.load(str(GAIT))
    probe = GustyBipedEnv(wind_level=3, **env_kwargs)
    gait = gaits.make_gait(probe, dataclasses.replace(config,
                                                      control_period_s=probe.control_period_s))
    probe.close()
    return gait, env_kwargs


def test_a_policy_that_walks_runs_every_episode_and_scores_as_without_the_stop():
    gait, env_kwargs = _committed_gait()
    full = evaluate_policy(gait, env_kwargs, wind_level=3, episodes=3, seed=10_000)
    assert full.walking_rate == 1.0  # the committed gait walks at level 3
    stopped = evaluate_policy(gait, env_kwargs, wind_level=3, episodes=3, seed=10_000,
                              stop_below=1.0)
    assert stopped.episodes == 3
    assert stopped.returns == full.returns and stopped.distances_m == full.distances_m


def _in_process_helper(policy, env_kwargs, wind_level, started):
    """A helper as checkpoint.test_workers gives one, on its own env in this process."""
    from gustwind.rollout import judged_episode

    env = GustyBipedEnv(wind_level=wind_level, **env_kwargs)

    def start(seed):
        started.append(seed)
        facts = judged_episode(env, policy, seed)
        return lambda: facts
    return start


@pytest.mark.parametrize("helpers", [1, 2])
def test_helpers_play_episodes_beside_and_the_summary_is_the_one_process_one(helpers):
    """Episodes go in rounds over the helpers; counted in seed order with the same stop."""
    started = []
    alone = evaluate_policy(zero_policy, {}, wind_level=3, episodes=10, seed=0, stop_below=0.8)
    shared = evaluate_policy(zero_policy, {}, wind_level=3, episodes=10, seed=0, stop_below=0.8,
                             helpers=[_in_process_helper(zero_policy, {}, 3, started)
                                      for _ in range(helpers)])
    assert shared.episodes == alone.episodes == 3
    assert shared.returns == alone.returns and shared.lengths == alone.lengths
    # The helpers took seeds 1.. of each round: (0 | 1) (2 | 3), or (0 | 1 2) and the
    # third miss ends the first round (episode 3 of a second round is never started).
    assert started == ([1, 3] if helpers == 1 else [1, 2])

    gait, env_kwargs = _committed_gait()
    full = evaluate_policy(gait, env_kwargs, wind_level=3, episodes=3, seed=10_000)
    started = []
    beside = evaluate_policy(gait, env_kwargs, wind_level=3, episodes=3, seed=10_000,
                             stop_below=1.0,
                             helpers=[_in_process_helper(gait, env_kwargs, 3, started)
                                      for _ in range(helpers)])
    assert beside.returns == full.returns and beside.walking == full.walking == [True] * 3
    assert started == ([10_001] if helpers == 1 else [10_001, 10_002])
