"""The robustness map (gustrun.robustness): cells over wind level x direction, its files, its
input checks, and that each named direction blows where its name says."""
import csv
import json
import math

import numpy as np
import pytest

from gw_exp_helpers import ROOT
from gustrun.robustness import DIRECTIONS, main_robustness, robustness_map, write_map
from gustwind import info_keys as K
from gustwind.env import GustyBipedEnv

POLICY = str(ROOT / "docs" / "results" / "policies" / "d_td3_mathworks_level3_seed0_151k.pt")


@pytest.mark.parametrize("name, sign_x, sign_y", [
    ("to_left", 0, 1), ("to_right", 0, -1), ("head", -1, 0), ("tail", 1, 0)])
def test_each_direction_pushes_the_torso_where_its_name_says(name, sign_x, sign_y):
    env = GustyBipedEnv(wind_level=5, **DIRECTIONS[name])
    try:
        env.reset(seed=0)
        force = np.mean([env.step(np.zeros(10, np.float32))[4][K.WIND_FORCE_VEC_N][:2]
                         for _ in range(10)], axis=0)
        along = np.array([sign_x, sign_y], float)
        assert float(force @ along) > 0.9 * float(np.linalg.norm(force)) > 0
    finally:
        env.close()


def test_map_cells_files_and_calm_air_ignores_direction(tmp_path):
    from gustrun.evaluate import load_any_policy
    from gustrun.schema import TrialEnvSpec

    _, spec = load_any_policy(POLICY)
    lines = []
    cells = robustness_map(POLICY, TrialEnvSpec.of_stored(spec).test_env_kwargs(), levels=[0, 3],
                           directions=["to_left", "head"], episodes=1, workers=1,
                           progress=lines.append)
    assert [(c.wind_level, c.direction) for c in cells] == [
        (0, "to_left"), (0, "head"), (3, "to_left"), (3, "head")]
    assert len(lines) == 4 and lines[-1].startswith("[4/4] ")
    calm = [c for c in cells if c.wind_level == 0]
    assert calm[0].distance_m_mean == calm[1].distance_m_mean  # no wind, no direction
    trained = next(c for c in cells if c.wind_level == 3 and c.direction == "to_left")
    assert trained.walked_fraction == 1.0  # the wind it was trained in
    paths = write_map(cells, str(tmp_path), title="test")
    assert sorted(p.rsplit(".", 1)[1] for p in paths) == ["csv", "json", "md", "png"]
    rows = list(csv.DictReader(open(tmp_path / "robustness.csv")))
    assert len(rows) == 4 and float(rows[2]["walked_fraction"]) == 1.0
    assert len(json.load(open(tmp_path / "robustness.json"))["cells"]) == 4
    assert "| 3 | 1 / 1," in (tmp_path / "robustness.md").read_text()


def test_bad_input_is_one_line_before_any_episode(capsys):
    assert main_robustness(POLICY, levels=[13], directions=["head"], episodes=1, seed=0,
                           workers=1, out_dir=None) == 2
    assert "--wind-level" in capsys.readouterr().err
    assert main_robustness(POLICY, levels=[0, 2], directions=["sideways"], episodes=1, seed=0,
                           workers=1, out_dir=None) == 2
    assert "sideways" in capsys.readouterr().err
    assert main_robustness("/no/such/policy.pt", levels=[0], directions=["head"], episodes=1,
                           seed=0, workers=1, out_dir=None) == 2
    assert "no such file" in capsys.readouterr().err


def test_cli_robustness_writes_the_map_from_a_relative_path(tmp_path):
    """`gustwind evaluate PATH --robustness`, two workers, the policy given relative to cwd."""
    import os
    import shutil

    from gw_exp_helpers import gustwind

    shutil.copy(POLICY, tmp_path / "policy.pt")
    out = gustwind("evaluate", "policy.pt", "--robustness", "--wind-level", "0", "6",
                   "--directions", "tail", "to_right", "--episodes", "1", "--workers", "2",
                   "--out", "map", cwd=tmp_path)
    assert out.returncode == 0, out.stderr[-2000:]
    assert "[4/4] level" in out.stdout
    assert sorted(os.listdir(tmp_path / "map")) == [
        "robustness.csv", "robustness.json", "robustness.md", "robustness.png"]
    cells = json.load(open(tmp_path / "map" / "robustness.json"))["cells"]
    assert {(c["wind_level"], c["direction"]) for c in cells} == {
        (0, "tail"), (0, "to_right"), (6, "tail"), (6, "to_right")}
    bad = gustwind("evaluate", "policy.pt", "--robustness", "--wind-level", "13", cwd=tmp_path)
    assert bad.returncode != 0 and len(bad.stderr.strip().splitlines()) == 1

def test_tests_fix_the_wind_of_a_randomised_trial():
    from gustrun.schema import TrialEnvSpec

    spec = {"env": {"reward": "reshaped", "settings": {
        "profile": "mathworks", "episode_wind_levels": [0, 6], "episode_wind_directions_rad": [0]}}}
    env = TrialEnvSpec.of_stored(spec)
    assert env.test_env_kwargs() == {"profile": "mathworks", "reward": "reshaped"}
    assert env.env_kwargs()["episode_wind_levels"] == [0, 6]  # training still draws


def test_evaluate_set_changes_the_test_env_and_says_so(tmp_path):
    """`gustwind evaluate --set gust_sigma=0`: the same seeded episodes without gusts walk
    another distance, the JSON line names the setting, and the map's title carries it."""
    from gw_exp_helpers import gustwind

    def run(*extra):
        out = gustwind("evaluate", POLICY, "--wind-level", "5", "--episodes", "1", "--json",
                       *extra, cwd=tmp_path)
        assert out.returncode == 0, out.stderr[-2000:]
        return json.loads(out.stdout.strip().splitlines()[-1])

    gusty, calm = run(), run("--set", "gust_sigma=0")
    assert "env_settings" not in gusty and calm["env_settings"] == {"gust_sigma": 0}
    assert calm["distance_m_mean"] != gusty["distance_m_mean"]
    # train's --set path is taken too
    assert run("--set", "env.settings.gust_sigma=0")["distance_m_mean"] == calm["distance_m_mean"]
    out = gustwind("evaluate", POLICY, "--robustness", "--wind-level", "0", "--directions", "head",
                   "--episodes", "1", "--set", "gust_sigma=0", "--out", "map", cwd=tmp_path)
    assert out.returncode == 0, out.stderr[-2000:]
    assert json.load(open(tmp_path / "map" / "robustness.json"))["title"].endswith(
        "with gust_sigma=0")


@pytest.mark.parametrize("args, says", [
    (["--set", "gust_sigma"], "--set 'gust_sigma': expected NAME=VALUE"),
    (["--set", "bogus=1"], "--set bogus: not an env setting"),
    (["--set", "profile=default"], "--set profile: the robot is the policy's own"),
    (["--set", "episode_wind_levels=[0, 6]"], "--set episode_wind_levels: a test blows at --wind-level"),
    (["--set", "gust_sigma=abc"], "gust_sigma must be a number, got 'abc'"),
    (["--set", "gust_sigma=-1"], "gust_sigma must be >= 0"),
    (["--set", "gust_sigma=NaN"], "--set gust_sigma: nan is not a finite number"),
    (["--robustness", "--set", "wind_direction_rad=0"],
     "--set wind_direction_rad: each cell of the map sets its direction"),
])
def test_evaluate_set_refuses_what_a_test_cannot_take(tmp_path, args, says):
    from gw_exp_helpers import gustwind

    out = gustwind("evaluate", "/no/such/policy.pt", "--wind-level", "5", *args, cwd=tmp_path)
    assert out.returncode != 0
    (line,) = out.stderr.strip().splitlines()  # one line, before any policy is read
    assert says in line
