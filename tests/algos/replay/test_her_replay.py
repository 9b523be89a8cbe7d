"""Modified HER (paper 2.3, Algorithm 1) on synthetic episodes, in both buffers."""
import gymnasium as gym
import numpy as np
import pytest

from ray.rllib.env.single_agent_episode import SingleAgentEpisode

from algos.replay import HERTransitionReplayBuffer, her_relabel_count
from algos.replay.her import HERSettings
from algos.replay.her_episode_buffer import HEREpisodeReplayBuffer, HERPrioritizedEpisodeReplayBuffer

FALL = "fell"
OBS = gym.spaces.Box(-10, 10, (2,), np.float32)
ACT = gym.spaces.Box(-1, 1, (1,), np.float32)

#: Rewards 1..100 of a fallen 100-step episode after the rule (window 20, bonus 10): the
#: first 80 get +10, the 20 that led into the fall keep theirs (paper Algorithm 1).
FALLEN_100_RELABELED = np.concatenate([1.0 + np.arange(80) + 10.0, 1.0 + np.arange(80, 100)])


def make_episode(length, *, fell, truncated=False, terminated=None, reward=1.0):
    """Rewards are the step index + reward, so each transition is identifiable."""
    ep = SingleAgentEpisode(observation_space=OBS, action_space=ACT)
    ep.add_env_reset(observation=np.zeros(2, np.float32), infos={})
    for t in range(length):
        last = t == length - 1
        ep.add_env_step(
            observation=np.array([t + 1, 0], np.float32),
            action=np.array([0.1], np.float32),
            reward=reward + t,
            infos={FALL: bool(last and fell)},
            terminated=bool(last and (fell if terminated is None else terminated)),
            truncated=bool(last and truncated),
        )
    return ep


def chunks_of(length, split, **kw):
    """The same episode as RLlib's env runner would return it: two chunks."""
    full = make_episode(length, **kw)
    first = full[:split]
    second = full[split:]
    return first, second


def buffer(**kw):
    return HERTransitionReplayBuffer(1000, rng=np.random.default_rng(0), her=HERSettings(
        her=True, her_window=20, her_bonus=10.0, fall_info_key=FALL), **kw)


def stored_rewards(buf):
    return buf._arrays["rewards"][: len(buf)].copy()


@pytest.mark.parametrize("k, expected", [(15, 0), (19, 0), (20, 0), (21, 1), (100, 80)])
def test_relabel_count_follows_algorithm_1(k, expected):
    assert her_relabel_count(k, 20) == expected


@pytest.mark.parametrize("k", [15, 20, 100])
def test_fall_at_step_k(k):
    buf = buffer()
    buf.add_episodes([make_episode(k, fell=True).to_numpy()])
    base = 1.0 + np.arange(k, dtype=np.float32)
    n = max(0, k - 20)
    expected = base.copy()
    expected[:n] += 10.0
    np.testing.assert_allclose(stored_rewards(buf), expected)
    assert buf.num_relabeled == n
    # the last `window` transitions (those leading into the fall) keep their reward
    np.testing.assert_allclose(stored_rewards(buf)[-min(k, 20):], base[-min(k, 20):])
    assert buf._arrays["terminateds"][k - 1] == 1.0


def test_no_fall_is_stored_unchanged():
    buf = buffer()
    buf.add_episodes([make_episode(100, fell=False, truncated=True).to_numpy()])
    buf.add_episodes([make_episode(50, fell=False, terminated=True).to_numpy()])  # ended, not a fall
    np.testing.assert_allclose(stored_rewards(buf)[:100], 1.0 + np.arange(100))
    assert buf.num_relabeled == 0
    # truncation is not termination: bootstrap through the time limit
    assert buf._arrays["terminateds"][99] == 0.0 and buf._arrays["terminateds"][149] == 1.0


def test_her_off_stores_falls_unchanged():
    buf = HERTransitionReplayBuffer(1000, rng=np.random.default_rng(0), her=HERSettings(her=False))
    buf.add_episodes([make_episode(100, fell=True).to_numpy()])
    np.testing.assert_allclose(stored_rewards(buf), 1.0 + np.arange(100))
    assert buf.num_relabeled == 0


def test_episode_split_over_two_chunks_relabels_earlier_chunk():
    first, second = chunks_of(100, 60, fell=True)
    buf = buffer()
    buf.add_episodes([first])  # iteration 1: not done yet, stored as is
    np.testing.assert_allclose(stored_rewards(buf), 1.0 + np.arange(60))
    assert len(buf._open) == 1
    other = make_episode(30, fell=False, truncated=True)  # another env's episode in between
    buf.add_episodes([other, second])  # iteration 2
    assert len(buf._open) == 0
    r = stored_rewards(buf)
    ep_rewards = np.concatenate([r[:60], r[90:]])
    np.testing.assert_allclose(ep_rewards, FALLEN_100_RELABELED)
    np.testing.assert_allclose(r[60:90], 1.0 + np.arange(30))  # the other episode untouched
    assert buf.num_relabeled == 80


def test_relabel_skips_transitions_already_overwritten():
    first, second = chunks_of(100, 60, fell=True)
    buf = HERTransitionReplayBuffer(70, rng=np.random.default_rng(0),
                                    her=HERSettings(her=True, fall_info_key=FALL))
    buf.add_episodes([first, second])  # 100 transitions into 70 slots: steps 0-29 are gone
    assert buf.num_relabeled == 50  # steps 30..79
    assert len(buf) == 70


def test_sample_shapes_and_seeded():
    a, b = buffer(), buffer()
    for buf in (a, b):
        buf.add_episodes([make_episode(50, fell=False, truncated=True)])
    sa, sb = a.sample(8, num_batches=3), b.sample(8, num_batches=3)
    assert sa["obs"].shape == (3, 8, 2) and sa["actions"].shape == (3, 8, 1) and sa["rewards"].shape == (3, 8)
    np.testing.assert_array_equal(sa["rewards"], sb["rewards"])
    # next_obs really is the successor of obs (obs[0] counts steps)
    np.testing.assert_allclose(sa["next_obs"][..., 0], sa["obs"][..., 0] + 1)


def test_state_round_trip():
    buf = buffer()
    first, _ = chunks_of(100, 60, fell=True)
    buf.add_episodes([first])
    clone = buffer()
    clone.set_state(buf.get_state())
    np.testing.assert_allclose(stored_rewards(clone), stored_rewards(buf))
    assert len(clone._open) == 1


def test_a_chunk_longer_than_the_buffer_gets_no_misplaced_bonus():
    # Capacity 5, a fallen 30-step episode in one chunk: HER owes the bonus to its first 10
    # transitions, all overwritten; the 5 kept are inside the 20-step window and keep theirs.
    buf = HERTransitionReplayBuffer(5, rng=np.random.default_rng(0), her=HERSettings(
        her=True, her_window=20, her_bonus=10.0, fall_info_key=FALL))
    buf.add_episodes([make_episode(30, fell=True)])
    np.testing.assert_allclose(stored_rewards(buf)[np.argsort(buf._arrays["obs"][:, 0])],
                               1.0 + np.arange(25, 30))
    assert buf.num_relabeled == 0


def test_open_episodes_that_stop_arriving_expire_after_a_resume():
    # A checkpoint taken with an episode open; after the resume the env runners start new
    # episodes, so the old record would stay open for ever (a leak). It expires at the first
    # add, and its stored transitions keep their rewards.
    buf = buffer()
    first, _ = chunks_of(100, 60, fell=True)
    buf.add_episodes([first])
    resumed = buffer()
    resumed.set_state(buf.get_state())
    assert len(resumed._open) == 1
    new_first, new_second = chunks_of(50, 30, fell=True)
    resumed.add_episodes([new_first])
    assert len(resumed._open) == 1 and resumed.num_expired_episodes == 1
    resumed.add_episodes([new_second])
    assert len(resumed._open) == 0
    np.testing.assert_allclose(stored_rewards(resumed)[:60], 1.0 + np.arange(60))
    assert resumed.num_relabeled == 30  # the new 50-step fall only


def test_live_restore_continues_an_open_episode():
    # Restored in the same process, the env runner continues the episode: HER still applies.
    buf = buffer()
    first, second = chunks_of(100, 60, fell=True)
    buf.add_episodes([first])
    restored = buffer()
    restored.set_state(buf.get_state())
    restored.add_episodes([second])
    assert restored.num_relabeled == 80 and len(restored._open) == 0


# --- the same rule on RLlib's episode buffers (SAC) --------------------------------------
@pytest.mark.parametrize("cls", [HEREpisodeReplayBuffer, HERPrioritizedEpisodeReplayBuffer])
def test_episode_buffers_relabel_split_episode(cls):
    buf = cls(capacity=10_000, her_window=20, her_bonus=10.0, fall_info_key=FALL)
    first, second = chunks_of(100, 60, fell=True)
    buf.add([first.to_numpy()])
    buf.add([make_episode(30, fell=True).to_numpy(), second.to_numpy()])
    stored = buf.episodes[buf.episode_id_to_index[first.id_] - buf._num_episodes_evicted]
    np.testing.assert_allclose(
        stored.get_rewards(),
        FALLEN_100_RELABELED,
    )
    assert buf.num_relabeled == 80 + 10  # the 30-step fall relabels its first 10


@pytest.mark.parametrize("field, value, words", [
    ("her_window", -1, "an integer >= 0"),
    ("her_window", 2.5, "an integer >= 0"),
    ("her_bonus", float("nan"), "a finite number"),
    ("her_bonus", "ten", "a finite number"),
    ("her", "yes", "true or false"),
    ("fall_info_key", "", "a string"),
])
def test_her_settings_are_checked_in_one_place_for_both_buffers(field, value, words):
    with pytest.raises(ValueError, match=f"HER settings: {field}: expected {words}"):
        HERSettings(**{field: value})
    if field != "her":  # RLlib's episode buffers take the same settings as keywords
        with pytest.raises(ValueError, match=f"{field}: expected {words}"):
            HEREpisodeReplayBuffer(capacity=10, **{field: value})


def test_her_settings_defaults_are_the_papers_and_read_from_any_settings():
    s = HERSettings()
    assert (s.her, s.her_window, s.her_bonus, s.fall_info_key) == (False, 20, 10.0, FALL)
    assert HERSettings.of({"her": True, "her_bonus": 0.1, "ou_sigma": 0.3}) == HERSettings(
        her=True, her_bonus=0.1)
    assert HEREpisodeReplayBuffer(capacity=10).her_settings == HERSettings(her=True)


def test_add_saved_carries_another_buffers_transitions_newest_last():
    """A start that carries a run's buffer (init_with: replay_buffer): the saved ring, wrapped
    or not, goes in oldest first, so a smaller buffer keeps the newest; the receiving
    buffer's sampling seed and counters stay its own."""
    def block(first, n):
        ids = np.arange(first, first + n, dtype=np.float32)
        return (np.stack([ids, ids], 1), ids[:, None] / 1000, ids, np.stack([ids, ids], 1) + 1,
                np.zeros(n, np.float32))

    source = HERTransitionReplayBuffer(10, rng=np.random.default_rng(0))
    source.add_transitions(*block(0, 7))
    source.add_transitions(*block(7, 6))  # 13 written: the ring holds 3..12, wrapped
    saved = source.get_state()

    for capacity, want in ((20, np.arange(3, 13)), (4, np.arange(9, 13))):
        rng = np.random.default_rng(5)
        target = HERTransitionReplayBuffer(capacity, rng=rng)
        assert target.add_saved(saved) == len(want)
        assert len(target) == len(want) and target.rng is rng
        rewards = target.get_state()["arrays"]["rewards"]
        order = np.roll(rewards, -(target.total_added % capacity)) if target.total_added > capacity else rewards
        np.testing.assert_array_equal(order, want)
        # The next transitions follow the carried ones.
        target.add_transitions(*block(100, 1))
        assert target.get_state()["arrays"]["rewards"][(target.total_added - 1) % capacity] == 100
    assert HERTransitionReplayBuffer(5, rng=np.random.default_rng(0)).add_saved(
        HERTransitionReplayBuffer(5, rng=np.random.default_rng(0)).get_state()) == 0
