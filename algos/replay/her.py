"""The paper's modified HER rule (section 2.3, Algorithm 1), independent of any storage.

When an episode ends in a fall after ``k`` transitions (Algorithm 1's ``fallen_index`` =
length of the state history at the fall) and ``k >= window``, the transitions with 0-based
index ``t < k - window`` are "successful" and get ``+bonus`` on their reward; the last
``window`` transitions (the ones that led into the fall) are stored as they were. Episodes
that do not end in a fall (time-limit truncation, or a termination the env does not flag
as a fall) are stored unchanged.

Choices where the paper is silent:
- ``k = window`` passes the test of line 14 but relabels nothing (the slice
  ``[0 : k - window]`` is empty), exactly as Algorithm 1 reads.
- The bonus is added once to the stored reward; no extra copy of the transition is stored
  (Algorithm 1 says "store ... without additional reward" for the tail and "add a reward of
  10" for the rest, i.e. one copy each).
- A fall is ``terminated and info[fall_info_key]`` on the episode's last step.
"""
from __future__ import annotations

import numpy as np


def her_relabel_count(num_transitions: int, window: int) -> int:
    """How many leading transitions of a fallen episode of this length get the bonus."""
    if num_transitions < window:
        return 0
    return num_transitions - window


def her_relabel_rewards(
    rewards: np.ndarray, *, fell: bool, window: int, bonus: float
) -> np.ndarray:
    """The rewards of one whole episode after the modified-HER rule (a new array)."""
    out = np.asarray(rewards, dtype=np.float32).copy()
    if fell:
        out[: her_relabel_count(len(out), window)] += bonus
    return out


def episode_fell(episode, fall_info_key: str) -> bool:
    """Whether an RLlib SingleAgentEpisode (chunk) ends in a fall."""
    if not episode.is_terminated:
        return False
    try:
        info = episode.get_infos(-1)
    except IndexError:
        return False
    return bool(info.get(fall_info_key, False)) if isinstance(info, dict) else False
