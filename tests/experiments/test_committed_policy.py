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
