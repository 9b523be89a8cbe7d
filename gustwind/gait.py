"""Gait measures that tell walking from hopping, leaping or diving (issue 2, info keys).

Sampled once per control step from the feet's ground contacts after the step.
"""
from __future__ import annotations


class GaitTracker:
    """Counts flight steps and alternating touch-downs over an episode.

    A touch-down is a foot's contact going from off to on between two control steps. An
    alternating step is a touch-down of one foot alone whose previous lone touch-down was
    the other foot's. Both feet landing in the same step (a two-footed hop) resets the
    alternation, so hopping on two feet, or on one foot, scores 0; walking L, R, L, R scores 3.
    """

    def __init__(self, left_contact: bool = True, right_contact: bool = True):
        self.reset(left_contact, right_contact)

    def reset(self, left_contact: bool = True, right_contact: bool = True) -> None:
        """Start an episode with the feet's contacts at reset."""
        self.contacts = (bool(left_contact), bool(right_contact))
        self.steps = 0
        self.flight_steps = 0
        self.alternating_steps = 0
        self.last_touchdown = None  # 0 left, 1 right, None: no lone touch-down yet
        self.air_steps = [0, 0]     # control steps each foot has been off the ground
        self.swing_steps = 0

    def update(self, left_contact: bool, right_contact: bool) -> None:
        """Record the contacts after one control step."""
        before = self.contacts
        now = self.contacts = (bool(left_contact), bool(right_contact))
        self.steps += 1
        if not (now[0] or now[1]):
            self.flight_steps += 1
        down = (now[0] and not before[0], now[1] and not before[1])
        self.swing_steps = 0
        if down[0] and down[1]:
            self.last_touchdown = None
        elif down[0] or down[1]:
            foot = 0 if down[0] else 1
            if self.last_touchdown is not None and foot != self.last_touchdown:
                self.alternating_steps += 1
                self.swing_steps = self.air_steps[foot]
            self.last_touchdown = foot
        for foot in (0, 1):
            self.air_steps[foot] = 0 if now[foot] else self.air_steps[foot] + 1

    @property
    def flight_fraction(self) -> float:
        """Share of the episode's control steps with neither foot on the ground."""
        return self.flight_steps / self.steps if self.steps else 0.0
