"""The modified HER rule (section 2.3) on RLlib's episode replay buffers, for SAC.

Use it by dotted path (RLlib 2.60 crashes on a class object in ``type``)::

    config.training(replay_buffer_config={
        "type": "algos.replay.her_episode_buffer.HERPrioritizedEpisodeReplayBuffer",
        "capacity": 1_000_000, "alpha": 0.6, "beta": 0.4,
        "her_window": 20, "her_bonus": 10.0, "fall_info_key": "fell",
    })

(or ``HEREpisodeReplayBuffer`` for uniform replay). Both names contain
"EpisodeReplayBuffer", so RLlib's Algorithm passes them the kwargs it passes its own
episode buffers. Note ``SACConfig.validate()`` only accepts RLlib's own buffer names: the
SAC config has to relax that check (e.g. a SACConfig subclass whose validate() swaps in an
accepted name around ``super().validate()``).

How: RLlib concatenates an episode's chunks into one stored episode (same ``id_``). When a
chunk arrives that ends the episode in a fall, the stored episode's rewards at global
steps t < k - window (k = the episode's length) get the bonus, in place, whether they
arrived in this chunk or earlier ones. If the early part was already evicted, only what
is still stored is changed. ``num_relabeled`` counts the transitions changed (lifetime).

This path is as slow as RLlib's episode buffers are; DDPG uses the flat
``HERTransitionReplayBuffer`` instead.
"""
from __future__ import annotations

import numpy as np

from ray.rllib.utils.replay_buffers.episode_replay_buffer import EpisodeReplayBuffer
from ray.rllib.utils.replay_buffers.prioritized_episode_buffer import (
    PrioritizedEpisodeReplayBuffer,
)

from algos.replay.her import HERSettings, episode_fell, her_relabel_count


class _HERMixin:
    def __init__(self, capacity: int = 10000, *, her_window: int = HERSettings.her_window,
                 her_bonus: float = HERSettings.her_bonus,
                 fall_info_key: str = HERSettings.fall_info_key, **kwargs):
        super().__init__(capacity, **kwargs)
        # RLlib builds these buffers from replay_buffer_config's keywords; the settings
        # (and their bounds) are HERSettings'.
        self.her_settings = HERSettings(her=True, her_window=her_window, her_bonus=her_bonus,
                                        fall_info_key=fall_info_key)
        self.num_relabeled = 0

    def add(self, episodes, **kwargs):
        episodes = episodes if isinstance(episodes, (list, tuple)) else [episodes]
        fallen = [
            (eps.id_, eps.t) for eps in episodes if eps.is_done and episode_fell(eps, self.her_settings.fall_info_key)
        ]
        super().add(episodes, **kwargs)
        for eps_id, final_t in fallen:
            self._relabel_stored(eps_id, final_t)

    def _relabel_stored(self, eps_id, final_t: int) -> None:
        idx = self.episode_id_to_index.get(eps_id)
        if idx is None:
            return
        stored = self.episodes[idx - self._num_episodes_evicted]
        # global step of the stored episode's first reward: t_started; the episode began
        # at step final_t - (whole length), which is 0 for episodes from env.reset().
        count = her_relabel_count(final_t, self.her_settings.her_window)
        first_global = stored.t_started
        n = min(len(stored), max(0, count - first_global))
        if n <= 0:
            return
        buf = stored.rewards
        lookback = buf.lookback
        if isinstance(buf.data, np.ndarray):
            buf.data[lookback : lookback + n] += np.asarray(self.her_settings.her_bonus, dtype=buf.data.dtype)
        else:
            for i in range(lookback, lookback + n):
                buf.data[i] = buf.data[i] + self.her_settings.her_bonus
        self.num_relabeled += n

    def get_state(self):
        state = super().get_state()
        state["her_num_relabeled"] = self.num_relabeled
        return state

    def set_state(self, state):
        self.num_relabeled = state.get("her_num_relabeled", 0)
        super().set_state(state)


class HEREpisodeReplayBuffer(_HERMixin, EpisodeReplayBuffer):
    """RLlib's uniform EpisodeReplayBuffer with the paper's modified HER."""


class HERPrioritizedEpisodeReplayBuffer(_HERMixin, PrioritizedEpisodeReplayBuffer):
    """RLlib's PrioritizedEpisodeReplayBuffer (SAC's default) with the modified HER."""
