"""gustwind distill: a student taught each wind cell by that cell's teacher (DAgger)."""
import json
import re

import numpy as np
import pytest

from gustrun.distill import DaggerSpec, DistillError, _fit, _student_net, cell_weights, load_distill
from gw_exp_helpers import ROOT, gustwind

LEVEL6 = ROOT / "docs" / "results" / "policies" / "d_td3_curriculum_level6_seed0_200k.pt"

FILE = f"""
name: pair
env: {{settings: {{profile: mathworks}}}}
teachers:
  - policy: {LEVEL6}
    levels: [6]
    directions: [to_left]
  - policy: {LEVEL6}
    mirror: true
    levels: [6]
    directions: [to_right]
student: {{hiddens: [32, 32]}}
dagger: {{iterations: 2, episodes: 1, epochs: 2, workers: 1}}
"""


@pytest.mark.parametrize("old, new, words", [
    ("name: pair", "name: pair\nepochs: 3", "epochs: unknown field"),
    ("levels: [6]\n    directions: [to_left]", "levels: [6]\n    directions: [to_left]\n    every: 1",
     "teachers[0].every: unknown field"),
    (f"policy: {LEVEL6}\n    mirror", "policy: nowhere.pt\n    mirror", "teachers[1].policy: no such file"),
    ("directions: [to_right]", "directions: [to_left]", "teachers[1]: level 6 to_left is taught by teachers[0] already"),
    ("directions: [to_right]", "directions: [sideways]", "teachers[1].directions[0]: unknown 'sideways'"),
    ("levels: [6]\n    directions: [to_left]", "levels: [13]\n    directions: [to_left]", "teachers[0].levels[0]:"),
    ("levels: [6]\n    directions: [to_left]", "directions: [to_left]", "teachers[0].levels: missing"),
    ("mirror: true", "mirror: yes please", "teachers[1].mirror: true or false"),
    ("episodes: 1", "episodes: 0", "dagger.episodes: must be a whole number >= 1"),
    ("iterations: 2", "iterations: 2.5", "dagger.iterations: must be a whole number >= 1"),
    ("epochs: 2", "epochs: 2, beta: 1.5", "dagger.beta: must be in [0, 1]"),
    ("epochs: 2", "epochs: 2, lr: 0", "dagger.lr: must be a number > 0"),
    ("epochs: 2", "epochs: 2, balance: 1", "dagger.balance: true or false"),
    ("hiddens: [32, 32]", "hiddens: [32, 0]", "student.hiddens: a list of layer widths"),
    ("{profile: mathworks}", "{profile: mathworks, max_torqe_nm: 1}", "env.settings:"),
    ("name: pair", "name: ''", "name: give the distillation a name"),
])
def test_a_bad_distill_file_is_a_one_line_error_naming_the_field(tmp_path, old, new, words):
    assert old in FILE
    (tmp_path / "d.yaml").write_text(FILE.replace(old, new))
    with pytest.raises(DistillError, match=re.escape(words)):
        load_distill(str(tmp_path / "d.yaml"))


def test_the_cli_says_a_bad_file_in_one_line_before_any_rollout(tmp_path):
    (tmp_path / "d.yaml").write_text(FILE.replace("episodes: 1", "episodes: 0"))
    out = gustwind("distill", "d.yaml", cwd=tmp_path)
    assert out.returncode == 2
    assert out.stderr.strip().splitlines() == [
        "gustwind distill: d.yaml: dagger.episodes: must be a whole number >= 1, got 0"]


def test_the_student_fits_its_labels():
    """The student's net (standardised inputs, tanh out) fits a smooth map of 44 inputs to 10
    actions in [-1, 1] to a small fraction of the labels' variance."""
    rng = np.random.default_rng(0)
    obs = rng.normal(3.0, 2.0, size=(4000, 44)).astype(np.float32)
    w = rng.normal(size=(44, 10)).astype(np.float32) / 20
    act = np.tanh((obs - 3.0) @ w).astype(np.float32)
    net = _student_net(44, 10, [64, 64], obs.mean(axis=0), obs.std(axis=0))
    import torch

    loss = _fit(net, torch.optim.Adam(net.parameters(), lr=1e-3), obs, act,
                DaggerSpec(epochs=30, batch_size=256), rng)
    assert loss < 0.05 * float(act.var())


def test_balanced_every_cell_weighs_the_same_in_the_loss():
    which = np.array([0] * 300 + [2] * 30 + [3] * 70)  # cell 1 gave no labels
    w = cell_weights(which)
    assert w.mean() == pytest.approx(1.0)
    assert [w[which == c].sum() for c in (0, 2, 3)] == pytest.approx([400 / 3] * 3)


@pytest.mark.slow
def test_a_distilled_student_is_a_policy_file_that_names_its_teachers(tmp_path):
    """Two rounds in two level-6 crosswinds: the first the teachers play alone and both walk
    (the curriculum policy to its left, its mirror image to its right: the mirror teaches the
    mirrored wind), every step labelled; the second the student plays half the steps. The
    student evaluates as any exported policy, in the settings the cells were played in."""
    (tmp_path / "d.yaml").write_text(FILE)
    out = gustwind("distill", "d.yaml", "--out", "s.pt", "--tracking-uri",
                   f"sqlite:///{tmp_path}/mlflow.db", cwd=tmp_path)
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-3000:]
    assert "[round 1/2] beta 1.000: walked L6 2/2; 800 labels" in out.stdout
    record = json.loads((tmp_path / "s.json").read_text())
    first, second = record["rounds"]
    assert first["walked"] == {"6:to_left": 1.0, "6:to_right": 1.0} and first["labels"] == 800
    assert second["beta"] == 0.5 and second["labels"] > 800
    out = gustwind("evaluate", "s.pt", "--wind-level", "0", "--episodes", "1", cwd=tmp_path)
    assert out.returncode == 0, out.stderr[-2000:]
    from gustrun.evaluate import load_policy_file

    policy, meta = load_policy_file(str(tmp_path / "s.pt"))
    assert meta["env"]["settings"] == {"profile": "mathworks"} and meta["trial"] == "pair"
    assert meta["checkpoint"] == "round 2 of 2"  # written after every round
    assert [t["mirror"] for t in meta["distilled_from"]] == [False, True]
    assert "mirrored at levels [6] x ['to_right']" in meta["note"]
    # The MLflow run: its settings, each round's numbers, the student.
    from mlflow.tracking import MlflowClient

    client = MlflowClient(f"sqlite:///{tmp_path}/mlflow.db")
    (run,) = client.search_runs([client.get_experiment_by_name("pair").experiment_id],
                                filter_string="tags.role = 'distill'")
    assert run.data.params["teachers.1.mirror"] == "True"
    assert run.data.params["dagger.iterations"] == "2"
    walks = sorted(client.get_metric_history(run.info.run_id, "distill/walking_rate/level6"),
                   key=lambda m: m.step)
    assert [m.step for m in walks] == [0, 1] and walks[0].value == 1.0
    assert {a.path for a in client.list_artifacts(run.info.run_id)} == {"s.pt", "s.json"}
    assert run.info.status == "FINISHED"
    action = policy(np.zeros(44, dtype=np.float32))
    assert action.shape == (10,) and np.all(np.abs(action) <= 1.0)


@pytest.mark.slow
def test_the_same_file_and_seed_give_the_same_student(tmp_path):
    (tmp_path / "d.yaml").write_text(FILE.replace("iterations: 2", "iterations: 1"))
    students = []
    for name, seed in (("a", "50000"), ("b", "50000"), ("c", "150000")):
        out = gustwind("distill", "d.yaml", "--out", f"{name}.pt", "--seed", seed,
                       "--tracking-uri", f"sqlite:///{tmp_path}/mlflow.db", cwd=tmp_path)
        assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-3000:]
        assert f"seeds {seed} on" in out.stdout
        import torch

        students.append(torch.jit.load(str(tmp_path / f"{name}.pt")).state_dict())
    same = [bool((students[0][k] == students[1][k]).all()) for k in students[0]]
    other = [bool((students[0][k] == students[2][k]).all()) for k in students[0]]
    assert all(same) and not all(other)
