"""env.wind_force_adaptive: each strong level's training force grown as the policy masters it.

A strong level's full force, blown at once, knocks the policy over within a second in
nearly every training episode (docs/results/every_wind.md: level 6 at 75 % of its force
survived 1-3 % of its training episodes), so the learner sees falls there and little else. A
fixed force curriculum (env.settings_curriculum) grows the force on a schedule whether or not
the policy keeps up. Here each level named in ``levels`` starts at ``start`` times its force
and moves by ``step`` after every ``episodes`` training episodes at that level: up (to at
most 1, the level's force) when at least ``raise_at`` of them passed, down (to no less than
``start``) when fewer than ``lower_at`` did; the count starts again after each judgement. An
episode passes when it walked (``judge: walked``, the default: the tests' walking verdict on
the training episode, exploration and all) or, with ``judge: survived``, when it did not fall
(a policy that stands in the wind passes that one: docs/results/every_wind.md). With ``judge:
tests`` no training episode counts: at every checkpoint test the deterministic policy also
plays each adapted level at its current training force (the test's episodes and directions,
its seeds), and the share of those that walked moves the scale. Under exploration a
training episode at a strong level walks far more rarely than the deterministic policy does
there (docs/results/every_wind.md, "automatic domain randomisation"), so the training
judges held levels 5-6 at their start. That is automatic domain randomisation (OpenAI et al.
2019, "Solving Rubik's Cube"), with each level's force as the range and the walks at its
edge as the performance there (judge tests: ADR's own boundary evaluation).

The env runners get the scales as ``level_force_scales`` (gustwind.config.WindConfig: entry L
multiplies level L's force). Only the training wind: the checkpoint tests and the evaluation
blow the file's force, so they say how far the policy is from the goal while the training
force grows.
"""
from __future__ import annotations

from gustrun.schema import ForceAdaptiveSpec


class AdaptiveForce:
    """Each adapted level's force scale and the training episodes counted since it last moved."""

    def __init__(self, rule: ForceAdaptiveSpec, state: dict | None = None):
        self.rule = rule
        scales = (state or {}).get("scales") or {}  # a checkpoint's state(): str keys
        counts = (state or {}).get("counts") or {}
        self.scales: dict[int, float] = {
            int(lv): float(scales.get(str(lv), rule.start)) for lv in rule.levels}
        #: level -> [episodes, passed] since its scale last moved
        self.counts: dict[int, list] = {
            int(lv): [int(c) for c in counts.get(str(lv), (0, 0))] for lv in rule.levels}

    def record(self, level: float, walked: bool, fell: bool) -> None:
        """One finished training episode at ``level``: it passes when it ``walked`` (judge
        walked) or did not fall (judge survived)."""
        level = int(round(level))
        if level in self.counts and self.rule.judge != "tests":
            count = self.counts[level]
            count[0] += 1
            count[1] += int(bool(walked) if self.rule.judge == "walked" else not fell)

    def update(self) -> dict[int, float]:
        """Judge every level with ``episodes`` counted since its last move: raise, lower or
        keep its scale, and count afresh. Returns the levels that moved, with their new scale."""
        moved = {}
        for level, (n, passed) in self.counts.items():
            if n >= self.rule.episodes:
                moved.update(self._judge(level, passed / n))
                self.counts[level] = [0, 0]
        return moved

    def judge_tests(self, walked: dict[int, float]) -> dict[int, float]:
        """judge tests: each adapted level's share of its edge test's episodes (the
        deterministic policy at the level's current scale) that walked moves its scale.
        Returns the levels that moved, with their new scale."""
        moved = {}
        for level, share in walked.items():
            if int(level) in self.scales:
                moved.update(self._judge(int(level), float(share)))
        return moved

    def _judge(self, level: int, share: float) -> dict[int, float]:
        """Raise, lower or keep one level's scale by the share that passed at it."""
        r, scale = self.rule, self.scales[level]
        if share >= r.raise_at:
            scale = min(1.0, scale + r.step)
        elif share < r.lower_at:
            scale = max(r.start, scale - r.step)
        scale = round(scale, 6)  # no drift from repeated float steps
        if scale == self.scales[level]:
            return {}
        self.scales[level] = scale
        return {level: scale}

    def level_force_scales(self) -> list[float]:
        """The env setting ``level_force_scales``: entry L is level L's scale (1 for a level
        not adapted), up to the strongest adapted level."""
        out = [1.0] * (max(self.scales) + 1)
        for level, scale in self.scales.items():
            out[level] = scale
        return out

    def state(self) -> dict:
        """What a checkpoint keeps, so a --resume goes on with the same scales and counts."""
        return {"scales": {str(lv): s for lv, s in self.scales.items()},
                "counts": {str(lv): list(c) for lv, c in self.counts.items()}}
