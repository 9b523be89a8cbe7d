"""Gait measures: alternating steps and flight fraction tell walking from hopping."""
import pytest

from gustwind.gait import GaitTracker


def run(sequence, start=(True, True)):
    tracker = GaitTracker(*start)
    for left, right in sequence:
        tracker.update(left, right)
    return tracker


def test_walking_left_right_counts_alternating_steps():
    # stance swaps: lift R, put R down, lift L, put L down, ...
    walk = [(True, False), (True, True), (False, True), (True, True)] * 3
    tracker = run(walk)
    # touch-downs: R, L, R, L, R, L -> first sets the reference, 5 alternations
    assert tracker.alternating_steps == 5
    assert tracker.flight_fraction == 0.0


def test_two_footed_hopping_scores_no_steps_and_shows_flight():
    hop = [(False, False), (False, False), (True, True)] * 4
    tracker = run(hop)
    assert tracker.alternating_steps == 0
    assert tracker.flight_fraction == pytest.approx(8 / 12)


def test_one_footed_hopping_scores_no_steps():
    hop = [(False, False), (True, False)] * 5
    tracker = run(hop, start=(True, False))
    assert tracker.alternating_steps == 0
    assert tracker.flight_fraction == pytest.approx(0.5)


def test_running_with_flight_between_alternating_feet_counts_steps():
    run_gait = [(True, False), (False, False), (False, True), (False, False)] * 3
    tracker = run(run_gait, start=(False, False))
    assert tracker.alternating_steps == 5
    assert tracker.flight_fraction == pytest.approx(0.5)


def test_reset_clears_the_counts():
    tracker = run([(False, False), (True, False), (False, True)])
    tracker.reset()
    assert (tracker.steps, tracker.flight_steps, tracker.alternating_steps) == (0, 0, 0)
    assert tracker.flight_fraction == 0.0


def test_swing_steps_give_the_landing_foots_air_time_at_alternating_touchdowns_only():
    tracker = GaitTracker(True, True)
    swings = []
    # R swings 2 steps and lands (the first lone touch-down: a reference, not an alternation),
    # L swings 3 steps and lands (alternating: 3), R swings 1 and lands (1), R again (0: the
    # same foot twice is a shuffle)
    for contacts in [(True, False), (True, False), (True, True),
                     (False, True), (False, True), (False, True), (True, True),
                     (True, False), (True, True), (True, False), (True, True)]:
        tracker.update(*contacts)
        swings.append(tracker.swing_steps)
    assert swings == [0, 0, 0, 0, 0, 0, 3, 0, 1, 0, 0]
    assert tracker.alternating_steps == 2
