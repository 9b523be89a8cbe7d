"""Issue 7's "stable walking" verdict on one evaluation episode (gustrun.evaluate.walks)."""
import pytest

from gustrun.evaluate import WALKING, walks

LEG = 0.21
WALK = dict(fell=False, ground_share=0.97, alternating_steps=12, speed_mps=0.35,
            max_abs_y_m=0.1, leg_length_m=LEG)


def test_a_walk_passes():
    assert walks(**WALK)


@pytest.mark.parametrize("change", [
    {"fell": True},                  # it must survive the 10 s
    {"ground_share": 0.6},           # hopping or bounding: feet off the ground too long
    {"alternating_steps": 1},        # a shuffle or a one-legged hop
    {"speed_mps": 0.01},             # standing still
    {"speed_mps": -0.2},             # walking backwards
    {"speed_mps": 1.5},              # beyond Froude 0.5: running, not walking
    {"max_abs_y_m": 0.6},            # off the path
])
def test_each_criterion_can_fail_it(change):
    assert not walks(**{**WALK, **change})


def test_the_speed_limit_is_froude_one_half():
    limit = WALKING.max_speed_mps(LEG)
    assert limit == pytest.approx((0.5 * 9.81 * LEG) ** 0.5)
    assert walks(**{**WALK, "speed_mps": limit * 0.99})
    assert not walks(**{**WALK, "speed_mps": limit * 1.01})
