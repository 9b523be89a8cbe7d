"""Replay buffers with the paper's modified HER (section 2.3, Algorithm 1).

- ``HERTransitionReplayBuffer``: flat numpy ring of transitions, what DDPG uses.
- The HER rule itself: ``algos.replay.her``.
"""
from algos.replay.her import episode_fell, her_relabel_count
from algos.replay.transition_buffer import HERTransitionReplayBuffer

__all__ = ["HERTransitionReplayBuffer", "episode_fell", "her_relabel_count"]
