"""env.wind_adaptive: the training episodes' wind levels weighted by where the policy falls.

Where each training episode draws its wind level from a list (``env.settings.
episode_wind_levels``, or a ``wind_curriculum`` stage of level lists), the draw is uniform:
a level the policy has mastered takes as many episodes as one it falls in at once, and a
fall lasts a second, so a level that blows the policy over gets a few per cent of the env
steps however often it is drawn. With ``wind_adaptive: true`` the trial reweights the list
after every iteration from its own training episodes: a level's weight is
:data:`FLOOR` plus the share of its last :data:`WINDOW` episodes that fell (1 until it has
:data:`MIN_EPISODES`), so a mastered level keeps a small share (kept in the mix, not
forgotten) and the levels the policy still falls in take the rest: prioritized level replay
(Jiang et al. 2021) with the fall share as the score. The env runners get the weights as a
list of :data:`SLOTS` levels, each level at least once. With ``wind_adaptive_score:
not_walking`` an episode counts against its level when it was not stable walking (a level
the policy survives in standing still keeps its draws); the record is the same either way,
one 0/1 per episode.
"""
from __future__ import annotations

from collections import deque

FLOOR = 0.1
"""A level's weight beyond its fall share: a level never fallen in is drawn a tenth as often
as one always fallen in, and 1/11 as often as a level not yet tried enough."""
WINDOW = 50
"""Training episodes per level the fall share is taken over."""
MIN_EPISODES = 10
"""A level with fewer recorded episodes counts as fallen in every time (weight 1 + FLOOR)."""
SLOTS = 20
"""Entries of the list the env runners draw from (each level at least one)."""


class AdaptiveWind:
    """The recent falls of each level and the weighted list they give."""

    def __init__(self, state: dict | None = None):
        self.falls: dict[int, deque] = {
            int(level): deque((int(f) for f in falls), maxlen=WINDOW)
            for level, falls in (state or {}).items()}

    def record(self, level: float, fell: float) -> None:
        """One finished training episode at ``level`` (fell: 1.0 where it counts against
        the level, a fall or, under the not_walking score, no walk; else 0.0)."""
        self.falls.setdefault(int(round(level)), deque(maxlen=WINDOW)).append(int(bool(fell)))

    def weights(self, levels) -> dict[int, float]:
        """Each distinct level's weight (FLOOR + its recent fall share, or 1 + FLOOR)."""
        out = {}
        for level in sorted({int(v) for v in levels}):
            falls = self.falls.get(level, ())
            share = sum(falls) / len(falls) if len(falls) >= MIN_EPISODES else 1.0
            out[level] = FLOOR + share
        return out

    def fall_shares(self) -> dict[int, float]:
        """Each recorded level's share of its last WINDOW episodes that fell."""
        return {level: sum(f) / len(f) for level, f in sorted(self.falls.items()) if f}

    def draw_list(self, levels) -> list[int]:
        """The list the env runners draw each episode's level from: each level repeated in
        proportion to its weight, SLOTS entries about, every level at least once."""
        weights = self.weights(levels)
        total = sum(weights.values())
        return [level for level, w in weights.items()
                for _ in range(max(1, round(SLOTS * w / total)))]

    def state(self) -> dict:
        """Plain data for the trial's checkpoint (a --resume goes on with the same record)."""
        return {str(level): list(falls) for level, falls in self.falls.items()}
