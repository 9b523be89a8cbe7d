"""Wind model: Table 2 calibration, calm level 0, direction (paper 3.3)."""
import math

import numpy as np
import pytest

from gustwind.config import WindConfig
from gustwind.wind import TABLE2, WindModel, beaufort_mean_speed_mps

EPISODE_STEPS = 400


def episode_average_forces(level, n_episodes, seed=0, config=WindConfig()):
    rng = np.random.default_rng(seed)
    averages = []
    for _ in range(n_episodes):
        wind = WindModel(config, level, rng)
        wind.reset()
        averages.append(np.mean([np.linalg.norm(wind.step()) for _ in range(EPISODE_STEPS)]))
    return np.array(averages)


@pytest.mark.parametrize("level", sorted(TABLE2))
def test_episode_average_force_matches_table2_within_10_percent(level):
    forces = episode_average_forces(level, 200, seed=level)
    target = TABLE2[level][1]
    assert forces.mean() == pytest.approx(target, rel=0.10)
    # and the analytic expectation is on target by construction
    wind = WindModel(WindConfig(), level, np.random.default_rng(0))
    assert wind.expected_force_n() == pytest.approx(target, rel=1e-9)


def test_uncalibrated_drag_is_the_plain_formula():
    config = WindConfig(calibrate_to_table2=False)
    wind = WindModel(config, 6, np.random.default_rng(0))
    v2 = 12.22 ** 2 + 0.3 ** 2 / (2 * 0.15)
    assert wind.expected_force_n() == pytest.approx(0.5 * 1.225 * 0.0064 * 1.2 * v2)


def test_forces_grow_with_level():
    means = [episode_average_forces(level, 20).mean() for level in range(1, 13)]
    assert all(b > a for a, b in zip(means, means[1:]))


def test_level_zero_is_calm_no_force_no_gust():
    rng = np.random.default_rng(0)
    wind = WindModel(WindConfig(), 0, rng)
    assert np.array_equal(wind.reset(), np.zeros(3))
    for _ in range(100):
        assert np.array_equal(wind.step(), np.zeros(3))
    assert wind.speed_mps == 0.0 and wind.force_n == 0.0


def test_beaufort_speeds_follow_table2_and_the_beaufort_relation():
    for level, (speed, _) in TABLE2.items():
        assert beaufort_mean_speed_mps(level) == speed
    assert beaufort_mean_speed_mps(0) == 0.0
    assert beaufort_mean_speed_mps(8) == pytest.approx(0.836 * 8 ** 1.5)


def test_default_direction_is_across_the_walking_direction():
    wind = WindModel(WindConfig(), 5, np.random.default_rng(0))
    for _ in range(50):
        fx, fy, fz = wind.step()
        assert fy > 0 and abs(fx) < 1e-12 * fy and fz == 0.0


def test_direction_is_configurable():
    wind = WindModel(WindConfig(wind_direction_rad=0.0), 5, np.random.default_rng(0))
    fx, fy, _ = wind.step()
    assert fx > 0 and abs(fy) < 1e-12
    wind = WindModel(WindConfig(wind_direction_rad=math.pi / 4), 5, np.random.default_rng(0))
    fx, fy, _ = wind.step()
    assert fx == pytest.approx(fy)


def test_direction_can_vary_as_an_ou_process():
    config = WindConfig(wind_direction_sigma_rad=0.3)
    wind = WindModel(config, 5, np.random.default_rng(0))
    wind.reset()
    directions = []
    for _ in range(400):
        fx, fy, _ = wind.step()
        directions.append(math.atan2(fy, fx))
        assert math.atan2(fy, fx) == pytest.approx(math.remainder(wind.direction_rad, 2 * math.pi))
    assert np.std(directions) > 0.05
    # it reverts to the configured mean: the start of each episode is at the mean
    assert wind.reset()[1] > 0 and wind.direction_rad == math.pi / 2


def test_same_seed_same_wind():
    def forces(seed):
        wind = WindModel(WindConfig(), 4, np.random.default_rng(seed))
        wind.reset()
        return np.array([wind.step() for _ in range(50)])

    assert np.array_equal(forces(3), forces(3))
    assert not np.allclose(forces(3), forces(4))


@pytest.mark.parametrize("level", [-1, 13, 2.5, "3", True, None])
def test_bad_level_raises_naming_the_range(level):
    with pytest.raises(ValueError, match=r"wind_level .*0\.\.12"):
        WindModel(WindConfig(), level, np.random.default_rng(0))


def test_episode_wind_is_drawn_from_the_choices_and_seeded():
    from gustwind import info_keys as K
    from gustwind.env import GustyBipedEnv

    env = GustyBipedEnv(wind_level=3, episode_wind_levels=[0, 2, 6],
                        episode_wind_directions_rad=[0.0, math.pi])
    try:
        drawn = []
        for seed in range(30):
            _, info = env.reset(seed=seed)
            drawn.append((info[K.WIND_LEVEL], round(info[K.WIND_DIRECTION_RAD], 6)))
        assert {lv for lv, _ in drawn} == {0, 2, 6}
        assert {d for _, d in drawn} == {0.0, round(math.pi, 6)}
        again = [(env.reset(seed=seed)[1][K.WIND_LEVEL]) for seed in range(30)]
        assert again == [lv for lv, _ in drawn]  # a seed gives the same episode wind
        # The drawn level is the wind that blows: a level-6 episode's mean force is larger.
        forces = {}
        for seed in range(30):
            _, info = env.reset(seed=seed)
            f = [np.linalg.norm(env.step(np.zeros(10, np.float32))[4][K.WIND_FORCE_VEC_N])
                 for _ in range(5)]
            forces.setdefault(info[K.WIND_LEVEL], []).append(np.mean(f))
        assert np.mean(forces[6]) > 5 * np.mean(forces[2]) and max(forces[0]) == 0.0
    finally:
        env.close()


def test_episode_wind_choices_off_keep_the_random_stream():
    from gustwind.env import GustyBipedEnv

    plain, drawn = GustyBipedEnv(wind_level=3), GustyBipedEnv(wind_level=3, episode_wind_levels=[3])
    try:
        a, _ = plain.reset(seed=4)
        b, _ = drawn.reset(seed=4)
        np.testing.assert_array_equal(a, b)  # draws come after the start pose's
    finally:
        plain.close()
        drawn.close()


@pytest.mark.parametrize("settings, field", [
    ({"episode_wind_levels": [3, 13]}, "episode_wind_levels"),
    ({"episode_wind_levels": 3}, "episode_wind_levels"),
    ({"episode_wind_directions_rad": [0.0, "north"]}, "episode_wind_directions_rad")])
def test_bad_episode_wind_choices_name_the_field(settings, field):
    from gustwind.env import GustyBipedEnv

    with pytest.raises(ValueError, match=field):
        GustyBipedEnv(**settings)



def test_every_tool_spells_the_wind_level_flag_one_way_with_one_default():
    """--wind-level L (gustwind.config.add_wind_level_option) in the CLI, scripts and
    benchmarks; --level is gone; a bad level is one line naming the flag and the range."""
    import argparse
    import pathlib
    import re

    from gustwind.config import DEFAULT_WIND_LEVEL, EnvConfig, add_wind_level_option

    root = pathlib.Path(__file__).resolve().parents[2]
    tools = [p for d in ("scripts", "benchmarks", "gustwind", "gustrun") for p in (root / d).rglob("*.py")]
    for path in tools:
        text = path.read_text()
        assert not re.search(r"""["']--levels?["']""", text), f"{path}: spell it --wind-level"
        assert not re.search(r"""["']--wind-level["'], type=int, default=\d""", text), (
            f"{path}: use add_wind_level_option (one default, checked)")
    assert EnvConfig.wind_level == DEFAULT_WIND_LEVEL
    parser = argparse.ArgumentParser(prog="tool")
    add_wind_level_option(parser)
    assert parser.parse_args([]).wind_level == DEFAULT_WIND_LEVEL
    assert parser.parse_args(["--wind-level", "6"]).wind_level == 6
    with pytest.raises(SystemExit):
        parser.parse_args(["--wind-level", "13"])


def test_a_named_fixed_direction_holds_still_over_a_policys_own_wander():
    """The maps' and the checkpoint tests' to_left, to_right, head and tail go over the
    policy's settings: a policy trained with a wandering direction is tested in a fixed one
    there (and in a wandering one under `wandering`)."""
    from gustwind.wind import WANDER_SIGMA_RAD, WIND_DIRECTIONS

    trained = {"wind_direction_sigma_rad": 0.3}
    for name in ("to_left", "to_right", "head", "tail"):
        config = WindConfig(**{**trained, **WIND_DIRECTIONS[name]})
        wind = WindModel(config, 5, np.random.default_rng(0))
        wind.reset()
        angles = {round(math.atan2(*wind.step()[1::-1]), 9) for _ in range(200)}
        assert angles == {round(math.remainder(config.wind_direction_rad, 2 * math.pi), 9)}, name
    assert WindConfig(**{**trained, **WIND_DIRECTIONS["wandering"]}).wind_direction_sigma_rad == WANDER_SIGMA_RAD
