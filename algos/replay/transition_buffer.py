"""A flat numpy ring buffer of transitions with the paper's modified HER (section 2.3).

Why not RLlib's episode replay buffers: sampling a batch of 256 from them costs tens of ms
(episode bookkeeping and the learner connector per sample), several times one DDPG update.
Here each sampled episode chunk is turned into arrays once, on ``add_episodes``; a sample is
a few fancy-indexing copies, done for many updates at once.

Chunks: an RLlib env runner returns an unfinished episode as a chunk and continues it in the
next ``sample()`` call (same ``episode.id_``). Transitions are stored as they arrive, so they
can be learned from at once; the buffer remembers where each open episode's transitions
went (global insertion counters), and when the episode's last chunk arrives and it ended in
a fall, the bonus is added in place to those of its earlier transitions that are still in
the buffer (not yet overwritten by the ring).

Stored per transition: obs, action, reward, next_obs, terminated. Truncation is not
termination, so a time-limit end stores terminated = 0 and the TD target bootstraps.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from algos.replay.her import HERSettings, episode_fell, her_relabel_count


@dataclass
class _OpenEpisode:
    """Where an unfinished episode's transitions went: (global start counter, length)."""

    segments: list = field(default_factory=list)
    length: int = 0


class HERTransitionReplayBuffer:
    """Uniform replay of (obs, action, reward, next_obs, terminated) with optional HER.

    Args:
        capacity: Maximum number of transitions kept (oldest overwritten first).
        rng: Generator for sampling (seed it for reproducible runs).
        her: The modified HER's settings (algos.replay.her.HERSettings; default: off).
    """

    def __init__(
        self,
        capacity: int,
        *,
        rng: np.random.Generator,
        her: HERSettings = HERSettings(),
    ):
        if capacity < 1:
            raise ValueError(f"replay_buffer_capacity must be >= 1, got {capacity}")
        if not isinstance(her, HERSettings):
            raise TypeError(f"her: expected algos.replay.her.HERSettings, got {her!r}")
        self.capacity = int(capacity)
        self.rng = rng
        self.her_settings = her
        self._arrays: dict[str, np.ndarray] | None = None
        #: Transitions ever added (the next write goes to slot total_added % capacity).
        self.total_added = 0
        #: Transitions whose reward got the HER bonus, lifetime.
        self.num_relabeled = 0
        self._open: dict[str, _OpenEpisode] = {}
        #: Ids of open episodes that stopped arriving (expired, see add_episodes), lifetime
        #: count and the recent ids themselves.
        self.num_expired_episodes = 0
        self._expired: dict[str, None] = {}

    # ------------------------------------------------------------------------- storage
    def __len__(self) -> int:
        return min(self.total_added, self.capacity)

    def _allocate(self, obs_shape, obs_dtype, act_shape) -> None:
        c = self.capacity
        self._arrays = {
            "obs": np.zeros((c, *obs_shape), dtype=np.float32),
            "next_obs": np.zeros((c, *obs_shape), dtype=np.float32),
            "actions": np.zeros((c, *act_shape), dtype=np.float32),
            "rewards": np.zeros(c, dtype=np.float32),
            "terminateds": np.zeros(c, dtype=np.float32),
        }

    def add_transitions(self, obs, actions, rewards, next_obs, terminateds) -> int:
        """Store a block of transitions; returns the global counter of the block's first one
        (even when the block is longer than the buffer and its oldest ones are dropped at
        once: they count as written and overwritten, so HER's counters stay aligned)."""
        obs = np.asarray(obs, dtype=np.float32)
        n = len(obs)
        if self._arrays is None:
            self._allocate(obs.shape[1:], obs.dtype, np.shape(actions)[1:])
        first = start = self.total_added
        if n == 0:
            return first
        if n > self.capacity:  # only the newest `capacity` survive anyway
            skip = n - self.capacity
            self.total_added += skip
            start += skip
            obs, actions, rewards = obs[skip:], actions[skip:], rewards[skip:]
            next_obs, terminateds = next_obs[skip:], terminateds[skip:]
            n = self.capacity
        slots = (start + np.arange(n)) % self.capacity
        a = self._arrays
        a["obs"][slots] = obs
        a["next_obs"][slots] = next_obs
        a["actions"][slots] = actions
        a["rewards"][slots] = rewards
        a["terminateds"][slots] = terminateds
        self.total_added += n
        return first

    def add_episodes(self, episodes) -> int:
        """Store the transitions of RLlib SingleAgentEpisode chunks; returns how many."""
        added = 0
        for ep in episodes:
            n = len(ep)
            if n == 0:
                continue
            obs = np.asarray(ep.get_observations(), dtype=np.float32)
            actions = np.asarray(ep.get_actions(), dtype=np.float32)
            rewards = np.asarray(ep.get_rewards(), dtype=np.float32)
            terminateds = np.zeros(n, dtype=np.float32)
            if ep.is_terminated:
                terminateds[-1] = 1.0
            start = self.add_transitions(obs[:-1], actions, rewards, obs[1:], terminateds)
            added += n
            if self.her_settings.her:
                self._track(ep.id_, start, n, ep.is_done,
                            episode_fell(ep, self.her_settings.fall_info_key))
        if self.her_settings.her and episodes:
            self._expire({ep.id_ for ep in episodes})
        return added

    def _expire(self, arrived: set) -> None:
        """Drop the records of open episodes that sent no chunk in this call.

        An env runner's sample() returns a chunk of every episode it is running, so an open
        episode missing from a call has ended without its last chunk: its env runner was
        restarted, or the run resumed from a checkpoint (new episodes). Its record would
        never close (a leak); it is dropped, and its stored transitions keep their rewards.
        Should it arrive after all (a sample that timed out), it is stored without HER."""
        stale = [k for k in self._open if k not in arrived]
        for k in stale:
            del self._open[k]
            self._expired[k] = None
        self.num_expired_episodes += len(stale)
        while len(self._expired) > 10_000:
            self._expired.pop(next(iter(self._expired)))

    # ------------------------------------------------------------------------- HER
    def _track(self, episode_id, start: int, n: int, done: bool, fell: bool) -> None:
        if episode_id in self._expired:  # its start is unknown: no HER for it
            if done:
                del self._expired[episode_id]
            return
        rec = self._open.get(episode_id)
        if rec is None:
            rec = self._open[episode_id] = _OpenEpisode()
        rec.segments.append((start, n))
        rec.length += n
        if not done:
            return
        del self._open[episode_id]
        if fell:
            self._relabel(rec.segments, her_relabel_count(rec.length, self.her_settings.her_window))

    def _relabel(self, segments, count: int) -> None:
        """Add the bonus to the first ``count`` transitions of an episode, where stored."""
        if count <= 0:
            return
        oldest_alive = self.total_added - self.capacity
        counters = []
        remaining = count
        for start, n in segments:
            take = min(n, remaining)
            counters.append(np.arange(start, start + take))
            remaining -= take
            if remaining == 0:
                break
        counters = np.concatenate(counters)
        counters = counters[counters >= oldest_alive]
        self._arrays["rewards"][counters % self.capacity] += self.her_settings.her_bonus
        self.num_relabeled += len(counters)

    # ------------------------------------------------------------------------- sampling
    def sample(self, batch_size: int, num_batches: int | None = None) -> dict:
        """Uniform sample; shape (batch_size, ...) or (num_batches, batch_size, ...)."""
        size = len(self)
        if size == 0:
            raise ValueError("cannot sample from an empty replay buffer")
        shape = (batch_size,) if num_batches is None else (num_batches, batch_size)
        idx = self.rng.integers(0, size, size=shape)
        return {k: v[idx] for k, v in self._arrays.items()}

    # ------------------------------------------------------------------------- state
    def get_state(self) -> dict:
        return {
            "arrays": None if self._arrays is None else {k: v[: len(self)].copy() for k, v in self._arrays.items()},
            "total_added": self.total_added,
            "num_relabeled": self.num_relabeled,
            "open": {k: (list(v.segments), v.length) for k, v in self._open.items()},
            "rng": self.rng.bit_generator.state,
        }

    def add_saved(self, state: dict) -> int:
        """Add the transitions of another buffer's :meth:`get_state` (a start that carries an
        earlier run's experience), oldest first, so that the newest survive where this
        buffer is the smaller. Its counters, open episodes and sampling seed stay this
        buffer's. Returns the transitions added."""
        arrays = state["arrays"]
        if arrays is None:
            return 0
        n = len(arrays["obs"])
        # A full ring was saved in slot order: its oldest transition is the next one written.
        oldest = state["total_added"] % n if state["total_added"] > n else 0
        order = np.roll(np.arange(n), -oldest)
        self.add_transitions(arrays["obs"][order], arrays["actions"][order],
                             arrays["rewards"][order], arrays["next_obs"][order],
                             arrays["terminateds"][order])
        return min(n, self.capacity)

    def set_state(self, state: dict) -> None:
        self.total_added = state["total_added"]
        self.num_relabeled = state["num_relabeled"]
        # Open episodes come back: a live restore may continue them. After a resume the env
        # runners start new ones instead; add_episodes then expires the stale records.
        self._open = {k: _OpenEpisode(list(s), n) for k, (s, n) in state["open"].items()}
        self.rng.bit_generator.state = state["rng"]
        arrays = state["arrays"]
        if arrays is None:
            self._arrays = None
            return
        self._allocate(arrays["obs"].shape[1:], None, arrays["actions"].shape[1:])
        for k, v in arrays.items():
            self._arrays[k][: len(v)] = v
