"""The paper's modified HER (section 2.3, Algorithm 1) as an RLlib episode replay buffer.

RLlib's SAC samples through its episode buffers (``add(episodes)``,
``sample(num_items=..., n_step=..., gamma=...)`` returning episodes for its learner
connector), so DDPG's flat ``algos.replay.HERTransitionReplayBuffer`` cannot stand in for
it. This class is RLlib's uniform ``EpisodeReplayBuffer`` plus the same HER rule
(``algos.replay.her``: ``episode_fell``, ``her_relabel_count``), so SAC and DDPG relabel
identically. SAC selects it by dotted path (``GustSACConfig`` lets that pass validation)::

    replay_buffer_config={"type": "algos.sac.her_buffer.HEREpisodeReplayBuffer",
                          "capacity": ..., "her_window": 20, "her_bonus": 10.0,
                          "fall_info_key": "fell"}

How: RLlib's buffer stores each episode once and appends later chunks of the same episode
to it (same ``id_``). When a chunk arrives that ends the episode in a fall, the episode's
total length k is its ``t_started`` + stored length, and the bonus is added in place to
the stored rewards of its steps t < k - window that are still in the buffer (an episode is
evicted whole, oldest first). Samples read the stored rewards, so n-step targets see the
bonus.
"""
from __future__ import annotations

import numpy as np

from ray.rllib.utils.replay_buffers.episode_replay_buffer import EpisodeReplayBuffer

from algos.replay.her import episode_fell, her_relabel_count


class HEREpisodeReplayBuffer(EpisodeReplayBuffer):
    """Uniform episode replay with the modified-HER reward bonus on fallen episodes.

    Args:
        capacity: Env steps kept (RLlib evicts whole episodes, oldest first).
        her_window: The last this-many steps before a fall keep their reward (paper: 20).
        her_bonus: Reward added to the earlier steps of a fallen episode (paper: 10).
        fall_info_key: Info key that is True on the last step of an episode that fell.
    """

    def __init__(
        self,
        capacity: int = 10000,
        *,
        her_window: int = 20,
        her_bonus: float = 10.0,
        fall_info_key: str = "fell",
        **kwargs,
    ):
        super().__init__(capacity=capacity, **kwargs)
        if her_window < 0:
            raise ValueError(f"her_window={her_window}: must be >= 0")
        self.her_window = int(her_window)
        self.her_bonus = float(her_bonus)
        self.fall_info_key = fall_info_key
        #: Stored transitions whose reward got the bonus, lifetime.
        self.num_relabeled = 0

    def add(self, episodes) -> None:
        episodes = episodes if isinstance(episodes, list) else [episodes]
        super().add(episodes)
        for chunk in episodes:
            if chunk.is_done and episode_fell(chunk, self.fall_info_key):
                self._relabel(chunk.id_)

    def _relabel(self, episode_id) -> None:
        index = self.episode_id_to_index.get(episode_id)
        if index is None or index < self._num_episodes_evicted:
            return  # already evicted whole
        stored = self.episodes[index - self._num_episodes_evicted]
        total_len = stored.t_started + len(stored)
        count = her_relabel_count(total_len, self.her_window) - stored.t_started
        if count <= 0:
            return
        rewards = stored.rewards
        start = rewards.lookback
        if isinstance(rewards.data, np.ndarray):
            rewards.data = rewards.data.astype(np.float32, copy=True)
            rewards.data[start : start + count] += self.her_bonus
        else:
            for i in range(start, start + count):
                rewards.data[i] = float(rewards.data[i]) + self.her_bonus
        self.num_relabeled += count

    def get_state(self):
        state = super().get_state()
        state["num_relabeled"] = self.num_relabeled
        return state

    def set_state(self, state) -> None:
        super().set_state(state)
        self.num_relabeled = int(state.get("num_relabeled", 0))
