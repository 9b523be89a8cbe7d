"""env.wind_adaptive: the training episodes' wind levels weighted by where the policy falls.

Where each training episode draws its wind level from a list (``env.settings.
episode_wind_levels``, or a ``wind_curriculum`` stage of level lists), the draw is uniform:
a level the policy has mastered takes as many episodes as one it falls in at once, and a
fall lasts a second, so a level that blows the policy over gets a few per cent of the env
steps however often it is drawn. With ``wind_adaptive: true`` the trial reweights the list
after every iteration from its own training episodes: a level's weight is the floor
(``env.wind_adaptive_floor``, :data:`FLOOR` by default) plus the share of its last
:data:`WINDOW` episodes that fell (1 until it has :data:`MIN_EPISODES`), so a mastered level
keeps a small share (kept in the mix, not forgotten) and the levels the policy still falls
in take the rest: prioritized level replay
(Jiang et al. 2021) with the fall share as the score. The env runners get the weights as a
list of :data:`SLOTS` levels, each level at least once. With ``wind_adaptive_score:
not_walking`` an episode counts against its level when it was not stable walking (a level
the policy survives in standing still keeps its draws); the record is the same either way,
one 0/1 per episode. With ``wind_adaptive_score: tests`` a level's share is the share of
its last checkpoint test's deterministic episodes that did not walk (the tests run at every
level every ``checkpoint.every_iterations``): exploration makes a tenth to a half of the
training episodes fall even at levels the policy walks, so the training falls say little
about which levels are learnt; a level not tested keeps its fall share.

With ``wind_adaptive_share: env_steps`` the weights are of env steps, not of episodes: each
level's weight is divided by the mean length of its recent episodes before the list is
made, so a level whose episodes fall after 40 steps is drawn ten times as often as one of
the same weight that lasts the 400, and the levels get the training experience (env steps)
in proportion to their weights. The list then has :data:`STEP_SLOTS` entries, so that a
mastered level's share is not held up by its one entry.
"""
from __future__ import annotations

from collections import deque

FLOOR = 0.1
"""A level's weight beyond its fall share by default (``env.wind_adaptive_floor``): a level
never fallen in is drawn a tenth as often as one always fallen in, and 1/11 as often as a
level not yet tried enough."""
WINDOW = 50
"""Training episodes per level the fall share is taken over."""
MIN_EPISODES = 10
"""A level with fewer recorded episodes counts as fallen in every time (weight 1 + FLOOR)."""
SLOTS = 20
"""Entries of the list the env runners draw from (each level at least one)."""
STEP_SLOTS = 100
"""The list's entries when the weights are of env steps (wind_adaptive_share: env_steps)."""


class AdaptiveWind:
    """The recent falls (and episode lengths) of each level and the weighted list they give.

    ``per_env_step``: the weights are of env steps (each divided by the level's mean recent
    episode length), else of episodes. ``floor``: a level's weight beyond its score."""

    def __init__(self, state: dict | None = None, per_env_step: bool = False,
                 floor: float = FLOOR):
        self.per_env_step = per_env_step
        self.floor = float(floor)
        self.falls: dict[int, deque] = {}
        self.lengths: dict[int, deque] = {}
        #: wind_adaptive_score: tests: each tested level's share of the last checkpoint
        #: test's episodes that did not walk, which replaces its fall share
        state = dict(state or {})
        self.tested: dict[int, float] = {
            int(lv): float(v) for lv, v in (state.pop("tested", None) or {}).items()}
        for level, record in state.items():
            if isinstance(record, dict):
                falls, lengths = record.get("falls", []), record.get("lengths", [])
            else:  # the record of a checkpoint from before lengths were kept
                falls, lengths = record, []
            self.falls[int(level)] = deque((int(f) for f in falls), maxlen=WINDOW)
            self.lengths[int(level)] = deque((float(n) for n in lengths), maxlen=WINDOW)

    def record(self, level: float, fell: float, length: float | None = None) -> None:
        """One finished training episode at ``level`` (fell: 1.0 where it counts against
        the level, a fall or, under the not_walking score, no walk; else 0.0) that lasted
        ``length`` env steps."""
        level = int(round(level))
        self.falls.setdefault(level, deque(maxlen=WINDOW)).append(int(bool(fell)))
        lengths = self.lengths.setdefault(level, deque(maxlen=WINDOW))
        if length is not None:
            lengths.append(float(length))

    def weights(self, levels) -> dict[int, float]:
        """Each distinct level's weight (floor + its recent fall share, or 1 + floor), of
        episodes; per_env_step: of env steps, so divided by the level's mean episode length
        (a level with none recorded takes the mean of the others')."""
        out = {}
        for level in sorted({int(v) for v in levels}):
            falls = self.falls.get(level, ())
            share = sum(falls) / len(falls) if len(falls) >= MIN_EPISODES else 1.0
            out[level] = self.floor + self.tested.get(level, share)
        if self.per_env_step:
            means = {lv: sum(n) / len(n) for lv, n in self.lengths.items() if n}
            default = sum(means.values()) / len(means) if means else 1.0
            out = {lv: w / max(means.get(lv, default), 1.0) for lv, w in out.items()}
        return out

    def fall_shares(self) -> dict[int, float]:
        """Each recorded level's share of its last WINDOW episodes that fell."""
        return {level: sum(f) / len(f) for level, f in sorted(self.falls.items()) if f}

    def draw_list(self, levels) -> list[int]:
        """The list the env runners draw each episode's level from: each level repeated in
        proportion to its weight, SLOTS (STEP_SLOTS) entries about, every level at least
        once."""
        weights = self.weights(levels)
        total = sum(weights.values())
        if total <= 0:  # floor 0 and every level mastered: draw them evenly
            weights, total = {level: 1.0 for level in weights}, float(len(weights))
        slots = STEP_SLOTS if self.per_env_step else SLOTS
        return [level for level, w in weights.items()
                for _ in range(max(1, round(slots * w / total)))]

    def state(self) -> dict:
        """Plain data for the trial's checkpoint (a --resume goes on with the same record)."""
        out: dict = {str(level): {"falls": list(falls),
                                  "lengths": list(self.lengths.get(level, ()))}
                     for level, falls in self.falls.items()}
        if self.tested:
            out["tested"] = {str(level): share for level, share in self.tested.items()}
        return out
