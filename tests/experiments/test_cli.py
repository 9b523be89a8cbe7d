"""The command line's small promises: --version, plain help, no store made by a report, paths
and --wind-level checked in one line before anything runs."""
import json

import pytest

from gw_exp_helpers import gustwind


def test_version_and_plain_top_level_help(tmp_path):
    out = gustwind("--version", cwd=tmp_path)
    assert out.returncode == 0 and out.stdout.startswith("gustwind ")
    out = gustwind("--help", cwd=tmp_path)
    assert out.returncode == 0
    assert "``" not in out.stdout  # no raw reStructuredText in the help
    for command in ("train", "evaluate", "export", "report", "check"):
        assert command in out.stdout


def test_report_of_a_missing_store_is_one_line_and_creates_nothing(tmp_path):
    out = gustwind("report", "nosuch", cwd=tmp_path)
    assert out.returncode == 2
    assert "no tracking store at" in out.stderr and out.stderr.strip().count("\n") == 0
    assert not (tmp_path / "mlflow.db").exists()


def test_check_prints_the_resolved_experiment_and_no_library_notices(tmp_path):
    import yaml

    from gw_exp_helpers import SMOKE

    out = gustwind("check", SMOKE, "--print", "--set", "algorithms[0].settings.her_bonus=0.5",
                   cwd=tmp_path)
    assert out.returncode == 0, out.stderr[-2000:]
    assert "You are running" not in out.stdout + out.stderr
    text = out.stdout.split("\nddpg-")[0]
    resolved = yaml.safe_load(text)
    assert resolved["algorithms"][0]["settings"]["her_bonus"] == 0.5
    assert resolved["budget"] and resolved["evaluation"]["episodes"] >= 0


def test_check_smoke_applies_the_smoke_block_and_local_no_longer_does(tmp_path):
    from gw_exp_helpers import ROOT

    paper = str(ROOT / "experiments" / "paper.yaml")
    full = gustwind("check", paper, cwd=tmp_path)
    smoke = gustwind("check", paper, "--smoke", cwd=tmp_path)
    assert full.returncode == 0 and smoke.returncode == 0, full.stderr + smoke.stderr
    assert full.stdout.strip().endswith("ok, 72 trials")
    assert smoke.stdout.strip().endswith("ok, 6 trials")
    old = gustwind("check", paper, "--local", cwd=tmp_path)  # check has no --local any more
    assert old.returncode == 2 and "--local" in old.stderr


def test_an_unusable_tracking_store_is_one_line_naming_the_fix_before_ray_starts(tmp_path):
    import socket

    from gw_exp_helpers import SMOKE

    missing = tmp_path / "no" / "such"
    out = gustwind("train", SMOKE, "--local", "--tracking-uri", f"sqlite:///{missing}/m.db",
                   "--storage", str(tmp_path / "ray"), cwd=tmp_path)
    assert out.returncode == 2
    assert f"Fix: mkdir -p {missing}" in out.stderr and out.stderr.strip().count("\n") == 0
    assert not (tmp_path / "ray").exists()  # nothing started
    with socket.socket() as s:  # a port no server listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    out = gustwind("train", SMOKE, "--local", "--tracking-uri", f"http://127.0.0.1:{port}",
                   "--storage", str(tmp_path / "ray"), cwd=tmp_path)
    assert out.returncode == 2
    assert "cannot reach the MLflow server" in out.stderr and "mlflow server --host" in out.stderr
    assert not (tmp_path / "ray").exists()


#: A committed policy, given as the README gives it: relative to the repository root.
POLICY = "docs/results/policies/d_td3_mathworks_level3_seed0_151k.pt"


@pytest.mark.parametrize("command", ["evaluate", "export"])
@pytest.mark.parametrize("path", ["nope/checkpoint_000001", "~/nope"])
def test_a_missing_path_is_no_such_file_in_one_line(tmp_path, command, path):
    from gw_exp_helpers import clean_env

    extra = ["--out", "p.pt"] if command == "export" else []
    out = gustwind(command, path, *extra, cwd=tmp_path, env=clean_env(HOME=str(tmp_path)))
    assert out.returncode == 2, out.stdout + out.stderr
    assert out.stderr.strip() == f"gustwind: error: {path}: no such file or directory"
    assert out.stdout == ""


def test_wind_level_is_checked_before_anything_runs_and_keeps_the_path():
    from gw_exp_helpers import ROOT

    out = gustwind("evaluate", POLICY, "--wind-level", "13", cwd=ROOT)
    assert out.returncode == 2 and out.stdout == ""  # no "evaluating ..." before the error
    assert out.stderr.strip() == "gustwind: error: --wind-level must be a Beaufort level 0..12, got 13"
    out = gustwind("evaluate", "--wind-level", "3", "x", POLICY, cwd=ROOT)
    assert out.returncode == 2 and "--wind-level x: not a Beaufort level" in out.stderr
    # --wind-level before the path: the path is still the path
    out = gustwind("evaluate", "--wind-level", "4", POLICY, "--episodes", "1", "--json", cwd=ROOT)
    assert out.returncode == 0, out.stderr[-2000:]
    verdict = json.loads(out.stdout.strip().splitlines()[-1])
    assert verdict["wind_level"] == 4 and verdict["episodes"] == 1


def test_hints_name_commands_the_users_shell_runs(monkeypatch, tmp_path):
    """A hint (`mlflow ui ...`, `gustwind train ... --resume`) runs as printed: the bare name
    where PATH finds this installation's, else its path, else `python -m`."""
    import os
    import sys
    from pathlib import Path

    from gustrun.console import runnable

    bin_dir = Path(sys.executable).parent
    monkeypatch.setenv("PATH", f"{bin_dir}{os.pathsep}/usr/bin:/bin")
    assert runnable("mlflow") == "mlflow"
    monkeypatch.setenv("PATH", "/usr/bin:/bin")  # the venv not active
    monkeypatch.chdir(bin_dir.parent.parent)  # the checkout that holds .venv
    assert runnable("mlflow") == os.path.join(bin_dir.parent.name, "bin", "mlflow")
    monkeypatch.chdir(tmp_path)  # elsewhere: the full path
    assert runnable("mlflow") == str(bin_dir / "mlflow")
    assert runnable("no-such-tool") == f"{sys.executable} -m no-such-tool"


def test_a_trial_too_big_for_the_local_ray_is_one_line_before_anything_starts(tmp_path):
    """--local starts a Ray of resources.local_num_cpus CPUs: a trial that needs more is said
    in one line, with the setting to change, before a store, a grid directory or Ray exist."""
    from gw_exp_helpers import SMOKE

    out = gustwind("train", SMOKE, "--local", "--set", "resources.local_num_cpus=1",
                   "--set", "env_runners.num_env_runners=2", cwd=tmp_path)
    assert out.returncode == 2, out.stdout[-2000:] + out.stderr[-2000:]
    (line,) = out.stderr.strip().splitlines()
    assert "trial needs 3 CPUs: main process 1 CPU + 2 env runners x 1 CPU; the cluster has 1 CPU" in line
    assert "resources.local_num_cpus" in line and "(now 1;" in line
    assert "started a local Ray" not in out.stdout
    assert not (tmp_path / "mlflow.db").exists() and not (tmp_path / "runs").exists()
