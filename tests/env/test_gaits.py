"""The optimised-gait tool: CMA-ES over the scripted gait, its file, and the replay command."""
import json
import subprocess
import sys

import numpy as np
import pytest

from gustwind import gaits
from gustwind.sanity import GaitConfig


def test_unit_coordinates_round_trip_and_clip_into_the_box():
    config = GaitConfig(period_s=0.5, stride_rad=0.1, kp_nm_per_rad=2.0)
    back = gaits.to_config(gaits.to_unit(config))
    for name in gaits.NAMES:
        assert getattr(back, name) == pytest.approx(getattr(config, name))
    low = gaits.to_config(np.full(len(gaits.NAMES), -3.0))
    assert all(getattr(low, n) == lo for n, (lo, _) in gaits.BOUNDS.items())


def test_the_stiffness_range_follows_the_actuators_torque_scale():
    geared = gaits.bounds_for(0.45)
    assert geared == gaits.BOUNDS
    mathworks = gaits.bounds_for(3.0)
    lo, hi = mathworks["kp_nm_per_rad"]
    assert (lo, hi) == pytest.approx((0.3 * 3.0 / 0.45, 5.0 * 3.0 / 0.45))
    assert {n: b for n, b in mathworks.items() if n != "kp_nm_per_rad"} == {
        n: b for n, b in gaits.BOUNDS.items() if n != "kp_nm_per_rad"}
    config = GaitConfig(kp_nm_per_rad=20.0)
    back = gaits.to_config(gaits.to_unit(config, mathworks), bounds=mathworks)
    assert back.kp_nm_per_rad == pytest.approx(20.0)


def test_optimise_writes_a_file_that_replay_reproduces(tmp_path):
    out = tmp_path / "gait.json"
    done = subprocess.run(
        [sys.executable, "-m", "gustwind.gaits", "optimise", "--profile", "mathworks",
         "--episodes", "1", "--generations", "2", "--popsize", "4", "--validation-episodes", "2",
         "--out", str(out)],
        capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    data = json.loads(out.read_text())
    assert set(data["gait"]) == set(gaits.NAMES) and data["env"]["profile"] == "mathworks"
    # the finalists (2 generation bests and the search mean) were scored on held-out seeds
    assert data["optimiser"]["validation"]["episodes"] == 2
    assert done.stdout.count("finalist") == 3 and "(search mean)" in done.stdout
    lo, hi = data["optimiser"]["bounds"]["kp_nm_per_rad"]
    assert lo <= data["gait"]["kp_nm_per_rad"] <= hi and hi == pytest.approx(5.0 * 3.0 / 0.45)
    # The objective is the mean return over seeds 0..episodes-1: replaying seed 0 gives it.
    config, env_kwargs = gaits.load(str(out))
    from gustwind.env import GustyBipedEnv
    env = GustyBipedEnv(wind_level=3, **env_kwargs)
    try:
        again = gaits.episode_returns(config, env, [0])[0]
    finally:
        env.close()
    assert again == pytest.approx(data["optimiser"]["best_objective"], rel=1e-9)
    replay = subprocess.run(
        [sys.executable, "-m", "gustwind.gaits", "replay", str(out), "--episodes", "2"],
        capture_output=True, text=True, timeout=300)
    assert replay.returncode == 0, replay.stderr
    verdict = json.loads(replay.stdout.strip().splitlines()[-1])
    for key in ("walked_fraction", "return_mean", "speed_mps_mean", "survived_fraction"):
        assert key in verdict
    assert verdict["episodes"] == 2


def test_replay_of_a_non_gait_file_is_a_one_line_error(tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text('{"weights": []}')
    done = subprocess.run([sys.executable, "-m", "gustwind.gaits", "replay", str(bad)],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 2
    assert "not a gait file" in done.stderr and "Traceback" not in done.stderr


def test_the_committed_mathworks_gait_still_walks():
    # docs/results/gaits/mathworks.json walked 10/10 test episodes at level 3 for a return of
    # 146 (docs/results/README.md section 0.8): a physics or reward change that breaks it shows here.
    import pathlib

    path = pathlib.Path(__file__).resolve().parents[2] / "docs" / "results" / "gaits" / "mathworks.json"
    summary = gaits.replay(str(path), wind_level=3, episodes=2)
    verdict = summary.verdict()
    assert verdict["walked_fraction"] == 1.0, verdict
    assert verdict["return_mean"] > 135, verdict


def test_replay_set_turns_the_wind(tmp_path):
    """`replay --set wind_direction_rad=...` overrides the file's env settings: the committed
    gait walks in its level-4 crosswind and is blown back over by the same wind head-on."""
    import pathlib

    path = pathlib.Path(__file__).resolve().parents[2] / "docs" / "results" / "gaits" / "mathworks.json"
    runs = {}
    for direction in ("1.5708", "3.1416"):
        done = subprocess.run([sys.executable, "-m", "gustwind.gaits", "replay", str(path),
                               "--wind-level", "4", "--episodes", "1",
                               "--set", f"wind_direction_rad={direction}"],
                              capture_output=True, text=True, timeout=300)
        assert done.returncode == 0, done.stderr
        runs[direction] = json.loads(done.stdout.strip().splitlines()[-1])
    assert runs["1.5708"]["walked_fraction"] == 1.0, runs
    assert runs["3.1416"]["survived_fraction"] == 0.0 and runs["3.1416"]["distance_m_mean"] < 0.5, runs
    done = subprocess.run([sys.executable, "-m", "gustwind.gaits", "replay", str(path),
                           "--set", "wind_direction=3"], capture_output=True, text=True, timeout=120)
    assert done.returncode == 2 and "wind_direction" in done.stderr and "Traceback" not in done.stderr
