"""The walking policy committed under docs/results/policies/ still walks with `gustwind
evaluate`, though it was trained before the default profile became mathworks (its settings
name no profile, so it is read as geared: gustwind.config.stored_env_settings)."""
import json

from gw_exp_helpers import ROOT, gustwind

POLICY = ROOT / "docs" / "results" / "policies" / "d_td3_level3_seed0_151k.pt"


def test_committed_policy_walks_at_level_3(tmp_path):
    out = gustwind("evaluate", str(POLICY), "--wind-level", "3", "--episodes", "2", cwd=tmp_path)
    assert out.returncode == 0, out.stderr[-2000:]
    verdict = json.loads(out.stdout.strip().splitlines()[-1])
    assert verdict["walked_fraction"] == 1.0 and verdict["distance_m_mean"] > 4.0


def test_committed_curriculum_policy_walks_at_level_6(tmp_path):
    """The wind-curriculum policy (docs/results/README.md section 0.9) walks in level-6 wind,
    where the paper's robots fall and the level-3 policies are blown over."""
    policy = ROOT / "docs" / "results" / "policies" / "d_td3_curriculum_level6_seed0_200k.pt"
    out = gustwind("evaluate", str(policy), "--wind-level", "6", "--episodes", "2", cwd=tmp_path)
    assert out.returncode == 0, out.stderr[-2000:]
    verdict = json.loads(out.stdout.strip().splitlines()[-1])
    assert verdict["wind_level"] == 6
    assert verdict["walked_fraction"] == 1.0 and verdict["distance_m_mean"] > 4.0


def test_the_best_policy_for_every_wind_walks_from_every_side_in_calm_air_and_at_level_4(tmp_path):
    """Issue 26's best policy for every wind (README "A walking policy") walks in calm air
    and at level 4 with the wind from either side, head-on and behind (its robustness map:
    every episode at levels 0-4). Level 6 from every side is the goal it does not reach yet."""
    policy = ROOT / "docs" / "results" / "policies" / "crossq_every_wind_force_curriculum_seed0_276k.pt"
    out = gustwind("evaluate", str(policy), "--robustness", "--wind-level", "0", "4", "--directions",
                   "to_left", "to_right", "head", "tail", "--episodes", "2", "--out", str(tmp_path / "map"),
                   cwd=tmp_path)
    assert out.returncode == 0, out.stderr[-2000:]
    cells = json.loads((tmp_path / "map" / "robustness.json").read_text())["cells"]
    assert {(c["wind_level"], c["direction"]) for c in cells} == {
        (lv, d) for lv in (0, 4) for d in ("to_left", "to_right", "head", "tail")}
    assert [c for c in cells if c["walked_fraction"] < 1.0] == []
    assert min(c["distance_m_mean"] for c in cells if c["wind_level"] == 0) > 4.0


def test_the_distilled_policy_walks_in_calm_air_and_at_level_6_to_the_left_and_behind(tmp_path):
    """Issue 26 item 5: the distilled policy for every wind (README "A walking policy",
    docs/distill.md) walks in calm air from every side and at level 6 with the wind to its
    left and behind (9/10 and 10/10 in its goal check); level 6 head-on it falls in, and to
    its right it walks 8/10."""
    policy = ROOT / "docs" / "results" / "policies" / "distilled_every_wind_seed150000.pt"
    out = gustwind("evaluate", str(policy), "--robustness", "--wind-level", "0", "6", "--directions",
                   "to_left", "to_right", "head", "tail", "--episodes", "2", "--out", str(tmp_path / "map"),
                   cwd=tmp_path)
    assert out.returncode == 0, out.stderr[-2000:]
    cells = {(c["wind_level"], c["direction"]): c
             for c in json.loads((tmp_path / "map" / "robustness.json").read_text())["cells"]}
    walking = {cell for cell, c in cells.items() if c["walked_fraction"] == 1.0}
    assert {(0, d) for d in ("to_left", "to_right", "head", "tail")} | {(6, "to_left"), (6, "tail")} <= walking
    assert cells[(6, "to_left")]["distance_m_mean"] > 4.0 and cells[(6, "tail")]["distance_m_mean"] > 4.0
