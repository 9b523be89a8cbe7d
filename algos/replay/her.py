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

from dataclasses import dataclass, fields

from algos.settings import Settings, setting
from gustwind.info_keys import FELL


@dataclass(frozen=True)
class HERSettings(Settings):
    """The modified HER's settings: their one home (defaults, docs, bounds), nested in every
    off-policy algorithm's settings (algos.off_policy.OffPolicySettings) and used by both HER
    buffers (algos.replay.transition_buffer, algos.replay.her_episode_buffer). The names are
    the experiment YAML's ``algorithm.settings`` names."""

    ALGORITHM = "HER"

    her: bool = setting(False, "boolean")
    """Apply the modified HER rule (paper 2.3, Algorithm 1) to episodes that end in a fall."""
    her_window: int = setting(20, "nonneg_int")
    """The last this-many transitions before a fall are stored without the bonus (paper: 20)."""
    her_bonus: float = setting(10.0, "finite")
    """Reward added to each earlier transition of a fallen episode (paper: 10)."""
    fall_info_key: str = setting(FELL, "info_key")
    """Info key whose truthy value on an episode's terminating step marks a fall."""

    @classmethod
    def of(cls, source) -> "HERSettings":
        """The HER settings of ``source``: a mapping or an object (an RLlib config) with
        these attributes; missing ones take their defaults."""
        get = source.get if isinstance(source, dict) else lambda k, d: getattr(source, k, d)
        return cls(**{f.name: get(f.name, f.default) for f in fields(cls)})


def her_relabel_count(num_transitions: int, window: int) -> int:
    """How many leading transitions of a fallen episode of this length get the bonus."""
    if num_transitions < window:
        return 0
    return num_transitions - window


def episode_fell(episode, fall_info_key: str) -> bool:
    """Whether an RLlib SingleAgentEpisode (chunk) ends in a fall."""
    if not episode.is_terminated:
        return False
    try:
        info = episode.get_infos(-1)
    except IndexError:
        return False
    return bool(info.get(fall_info_key, False)) if isinstance(info, dict) else False
