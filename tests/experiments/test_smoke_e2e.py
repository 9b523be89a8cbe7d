"""The README's main command end to end: `gustwind train experiments/smoke.yaml --local` with
the embedded default store (sqlite:///mlflow.db in the working directory), every algorithm
(DDPG variant D, SAC, A3C) as one trial each; then `evaluate` and `report` on what it left."""
import os
import re

import numpy as np
import pytest
from mlflow.tracking import MlflowClient

from gw_exp_helpers import SMOKE, gustwind

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def smoke_run(tmp_path_factory):
    cwd = tmp_path_factory.mktemp("smoke")
    out = gustwind("train", SMOKE, "--local", cwd=cwd)
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-3000:]
    client = MlflowClient(f"sqlite:///{cwd}/mlflow.db")
    exp = client.get_experiment_by_name("smoke")
    runs = client.search_runs([exp.experiment_id], filter_string="tags.role = 'trial'")
    return cwd, out, client, exp, {r.data.tags["algorithm"]: r for r in runs}


#: Other tools' lines that every run printed before issue 29 (and that --verbose still shows).
LIBRARY_CHATTER = (
    "Creating initial MLflow database tables", "Updating database tables",  # MLflow
    "Started a local Ray instance",  # Ray
    "Configuration for experiment", "Search algorithm", "View detailed results here",  # Tune
    "tensorboard --logdir", "Wrote the latest version of all result files",
    "core_worker.cc", "max_restarts",  # Ray's restartable-actor error, now fixed at its cause
    "\x1b[",  # raw colour codes in a log
    "You are running", "Install gputil", "Checkpoint successfully created",
    "pybullet build time", "RLModule(config=", "Token authentication is enabled",
)


def test_the_console_shows_only_gustwind_lines(smoke_run):
    out = smoke_run[1]
    console = out.stdout + out.stderr
    for chatter in LIBRARY_CHATTER:
        assert chatter not in console, chatter
    trials = ("ddpg-D_wind3_seed0", "sac_wind3_seed0", "a3c_wind3_seed0")
    own = ("gustwind: ", "grid: ", "trial ") + tuple(f"[{t}] " for t in trials) + trials
    assert [ln for ln in console.splitlines() if not ln.startswith(own)] == []
    # The progress display, as a log gets it (no terminal): honest shares of the budget.
    progress = [ln for ln in out.stdout.splitlines() if "] iter " in ln]
    assert progress and all("env steps/s" in ln and "ETA" in ln for ln in progress)
    shares = [int(s) for s in re.findall(r"\(\s*(\d+)%\)", out.stdout)]
    assert shares and max(shares) == 100
    assert all("ETA ?" not in ln for ln in progress)
    assert re.search(r"^grid: 1/3 trials done, \d running, \d queued  training ETA \d+m\d\ds",
                     out.stdout, re.M)
    assert re.search(r"^grid: 3/3 trials done \(\d+m\d\ds\)$", out.stdout, re.M)
    # The closing hint runs as printed, with or without the venv active.
    import shutil

    hint = next(ln for ln in out.stdout.splitlines() if "see the runs with:" in ln)
    command = hint.split("see the runs with: ", 1)[1].split(" ui --backend-store-uri ", 1)[0]
    if command.endswith(" -m mlflow"):
        command = command[:-len(" -m mlflow")]
    if os.sep in command:  # a path, relative to the directory the command ran in
        assert os.access(os.path.join(smoke_run[0], command), os.X_OK), hint
    else:
        assert shutil.which(command), hint


def test_verbose_shows_the_other_tools_lines(tmp_path):
    out = gustwind("train", SMOKE, "--local", "--verbose", "--only", "method=ddpg-D",
                   "--set", "evaluation.episodes=0", cwd=tmp_path)
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-3000:]
    console = out.stdout + out.stderr
    for chatter in ("Creating initial MLflow database tables", "Started a local Ray instance",
                    "Configuration for experiment", "View detailed results here"):
        assert chatter in console, chatter


def test_the_grid_run_holds_the_resolved_experiment(smoke_run):
    import yaml

    cwd, _, client, exp, _ = smoke_run
    grid = client.search_runs([exp.experiment_id], filter_string="tags.role = 'grid'")[0]
    path = client.download_artifacts(grid.info.run_id, "experiment.yaml", str(cwd))
    resolved = yaml.safe_load(open(path))
    assert resolved["name"] == "smoke" and {a["name"] for a in resolved["algorithms"]} == {"ddpg", "sac", "a3c"}


def test_one_run_per_trial_named_and_tagged(smoke_run):
    cwd, out, client, exp, runs = smoke_run
    assert (cwd / "mlflow.db").exists()  # the default store, in the working directory
    assert sorted(runs) == ["a3c", "ddpg", "sac"]
    assert runs["ddpg"].info.run_name == "ddpg-D / wind 3 / seed 0"
    parent = client.search_runs([exp.experiment_id], filter_string="tags.role = 'grid'")
    assert len(parent) == 1
    for algo, run in runs.items():
        tags = run.data.tags
        assert run.info.status == "FINISHED"
        assert tags["mlflow.parentRunId"] == parent[0].info.run_id
        assert tags["wind_level"] == "3" and tags["seed"] == "0"
        assert len(tags["code_version"]) >= 7
    assert runs["ddpg"].data.tags["variant"] == "D"
    assert "[ddpg-D_wind3_seed0] iter" in out.stdout  # the progress display


def test_params_are_the_resolved_config(smoke_run):
    _, _, _, _, runs = smoke_run
    p = runs["ddpg"].data.params
    assert p["spec.algorithm_settings.actor_hiddens"] == "[32, 32]"
    assert p["spec.algorithm_settings.her"] == "true"  # variant D
    assert p["spec.env.reward"] == "reshaped"
    assert p["spec.budget.episodes"] == "8"
    assert any(k.startswith("rllib.") for k in p)
    assert runs["sac"].data.params["spec.env.reward"] == "standard"


def test_metrics_are_a_filtered_set_stepped_by_episode(smoke_run):
    _, _, client, _, runs = smoke_run
    for algo, run in runs.items():
        keys = set(run.data.metrics)
        assert len(keys) < 80, sorted(keys)  # not RLlib's ~500
        for k in ("episode/return", "episode/length", "episode/distance_m",
                  "train/episode_return_mean_100", "train/env_steps", "train/falls",
                  "env/distance_m", "env/fall_rate", "eval/distance_m_mean", "eval/survival_rate"):
            assert k in keys, (algo, k)
        assert any(k.startswith("reward_term/") for k in keys)
        history = client.get_metric_history(run.info.run_id, "episode/return")
        steps = sorted(m.step for m in history)
        assert steps == list(range(1, len(steps) + 1))  # every episode once, no gaps
        assert len(steps) >= 8  # the budget
        returns = np.array([m.value for m in sorted(history, key=lambda m: m.step)])
        mean = {m.step: m.value for m in client.get_metric_history(run.info.run_id,
                                                                    "train/episode_return_mean_100")}
        last = max(mean)
        assert mean[last] == pytest.approx(returns[max(0, last - 100):last].mean())
        # the reward terms' per-episode sums add up to the episode returns (exact iteration means)
        per_iter = {m.step: m.value for m in client.get_metric_history(
            run.info.run_id, "train/episode_return_iter_mean")}
        term_sums = {}
        for key in keys:
            if key.startswith("reward_term/"):
                for m in client.get_metric_history(run.info.run_id, key):
                    term_sums[m.step] = term_sums.get(m.step, 0.0) + m.value
        assert term_sums and set(term_sums) == set(per_iter)
        for step, value in per_iter.items():
            assert term_sums[step] == pytest.approx(value, rel=1e-6, abs=1e-6), (algo, step)
        lengths = [m.value for m in client.get_metric_history(run.info.run_id, "episode/length")]
        assert all(1 <= n <= 400 for n in lengths)
    assert "explore/sigma" in runs["ddpg"].data.metrics
    assert "her/relabeled_transitions" in runs["ddpg"].data.metrics


def test_artifacts_best_checkpoint_curve_and_video(smoke_run):
    _, _, client, _, runs = smoke_run
    for run in runs.values():
        top = {a.path for a in client.list_artifacts(run.info.run_id)}
        assert {"checkpoints", "plots", "evaluation"} <= top
        best = {a.path for a in client.list_artifacts(run.info.run_id, "checkpoints/best")}
        assert "checkpoints/best/gustrun_trial.json" in best
        assert "checkpoints/best/learner_group" in best
        assert [a.path for a in client.list_artifacts(run.info.run_id, "plots")] == ["plots/learning_curve.png"]
        videos = client.list_artifacts(run.info.run_id, "evaluation")
        assert len(videos) == 1 and videos[0].path.endswith(".mp4") and videos[0].file_size > 1000


def test_evaluate_a_checkpoint_through_the_cli(smoke_run, tmp_path):
    cwd = smoke_run[0]
    trial_dirs = [d for d in (cwd / "runs" / "smoke").glob("*/ddpg-D_wind3_seed0_*")]
    assert len(trial_dirs) == 1
    checkpoints = sorted(trial_dirs[0].glob("checkpoint_*"))
    assert 1 <= len(checkpoints) <= 2  # the best and the latest
    video = tmp_path / "walk.mp4"
    out = gustwind("evaluate", str(checkpoints[-1]), "--wind-level", "5", "--episodes", "2",
                   "--video", str(video), cwd=tmp_path)
    assert out.returncode == 0, out.stderr[-2000:]
    assert "wind level 5: distance in 10 s" in out.stdout and "survival" in out.stdout
    assert video.stat().st_size > 1000
    # a trial directory means its best checkpoint; several levels give one summary each
    out = gustwind("evaluate", str(trial_dirs[0]), "--wind-level", "3", "6", "--episodes", "1",
                   cwd=tmp_path)
    assert out.returncode == 0, out.stderr[-2000:]
    summaries = [ln for ln in out.stdout.splitlines() if ln.startswith("wind level ")]
    assert [ln.split(":")[0] for ln in summaries] == ["wind level 3", "wind level 6"]
    assert all("stable walking" in ln for ln in summaries)
    # The closing hint of `train` names a trial directory that evaluate reads.
    hint = next(ln for ln in smoke_run[1].stdout.splitlines() if "test a kept policy" in ln)
    named = hint.split(" evaluate ", 1)[1].split(" --wind-level ", 1)[0]
    assert os.path.basename(named).split("_wind3_seed0_")[0] in ("ddpg-D", "sac", "a3c"), hint
    assert "each of the 3 trials is a directory of" in hint
    out = gustwind("evaluate", named, "--wind-level", "0", "--episodes", "1", cwd=tmp_path)
    assert out.returncode == 0 and "wind level 0: distance" in out.stdout, out.stderr[-2000:]
    # The experiment's directory: its newest grid, here of three trials, which it names.
    out = gustwind("evaluate", str(cwd / "runs" / "smoke"), "--episodes", "1", cwd=tmp_path)
    assert out.returncode != 0
    assert "a grid of 3 trials" in out.stderr and "ddpg-D_wind3_seed0_" in out.stderr, out.stderr


def test_export_a_policy_and_evaluate_it_without_the_checkpoint(smoke_run, tmp_path):
    import json

    cwd = smoke_run[0]
    trial_dir = next((cwd / "runs" / "smoke").glob("*/ddpg-D_wind3_seed0_*"))
    policy = tmp_path / "policies" / "d_smoke.pt"
    out = gustwind("export", str(trial_dir), "--out", str(policy), cwd=tmp_path)
    assert out.returncode == 0, out.stderr[-2000:]
    assert policy.is_file() and policy.stat().st_size < 5e6
    # The metadata names the checkpoint it came from, not a path of the exporting machine.
    from gustrun.evaluate import load_policy_file

    meta = load_policy_file(str(policy))[1]
    assert meta["checkpoint"].startswith("checkpoint_")
    assert str(cwd) not in json.dumps(meta) and "/" not in meta["checkpoint"]
    # Evaluated from the file alone: the trial's wind level (3) is the default, and the last
    # line is the JSON verdict; the same episodes as from the checkpoint.
    from_file = gustwind("evaluate", str(policy), "--episodes", "2", cwd=tmp_path)
    assert from_file.returncode == 0, from_file.stderr[-2000:]
    verdict = json.loads(from_file.stdout.strip().splitlines()[-1])
    for key in ("walked_fraction", "survived_fraction", "distance_m_mean", "speed_mps_mean"):
        assert key in verdict
    assert verdict["wind_level"] == 3 and verdict["episodes"] == 2
    from_ckpt = gustwind("evaluate", str(trial_dir), "--episodes", "2", cwd=tmp_path)
    again = json.loads(from_ckpt.stdout.strip().splitlines()[-1])
    assert again["distance_m_mean"] == pytest.approx(verdict["distance_m_mean"], abs=1e-6)
    bad = tmp_path / "bad.pt"
    bad.write_bytes(b"not a policy")
    out = gustwind("evaluate", str(bad), "--wind-level", "3", cwd=tmp_path)
    assert out.returncode == 2 and "not an exported gustwind policy" in out.stderr
    # SAC and A3C export the mode of their action distributions: the same episodes again.
    for algo in ("sac", "a3c"):
        trial = next((cwd / "runs" / "smoke").glob(f"*/{algo}_wind3_seed0_*"))
        policy = tmp_path / f"{algo}.pt"
        assert gustwind("export", str(trial), "--out", str(policy), cwd=tmp_path).returncode == 0
        pair = [json.loads(gustwind("evaluate", str(src), "--episodes", "1", "--json",
                                    cwd=tmp_path).stdout.strip().splitlines()[-1])
                for src in (trial, policy)]
        assert pair[1]["distance_m_mean"] == pytest.approx(pair[0]["distance_m_mean"], abs=1e-4)
        assert pair[1]["length_mean"] == pair[0]["length_mean"], algo


def test_evaluate_an_mlflow_trial_run_by_its_id(smoke_run, tmp_path):
    import json

    cwd, _, _, _, runs = smoke_run
    run_id = runs["ddpg"].info.run_id
    out = gustwind("evaluate", f"runs:/{run_id}", "--tracking-uri", f"sqlite:///{cwd}/mlflow.db",
                   "--episodes", "1", cwd=tmp_path)
    assert out.returncode == 0, out.stderr[-2000:]
    assert json.loads(out.stdout.strip().splitlines()[-1])["wind_level"] == 3
    bad = gustwind("evaluate", "runs:/nope", "--tracking-uri", f"sqlite:///{cwd}/mlflow.db",
                   cwd=tmp_path)
    assert bad.returncode == 2 and "no such run" in bad.stderr


#: How a user names the DDPG trial's checkpoint (issue 29: relative paths crashed in pyarrow).
CHECKPOINT_FORMS = ("relative", "dot-relative", "absolute", "home", "trial-dir", "mlflow-run")


def _checkpoint_argument(form: str, smoke_run) -> tuple[list[str], dict]:
    """The command-line arguments naming the smoke run's DDPG checkpoint in ``form``, and the
    environment to run with (the smoke directory is the working directory and, for ``~``, HOME)."""
    from gw_exp_helpers import clean_env

    cwd, _, _, _, runs = smoke_run
    trial = next((cwd / "runs" / "smoke").glob("*/ddpg-D_wind3_seed0_*"))
    checkpoint = sorted(trial.glob("checkpoint_*"))[-1]
    relative = str(checkpoint.relative_to(cwd))
    args = {"relative": [relative], "dot-relative": ["./" + relative],
            "absolute": [str(checkpoint)], "home": ["~/" + relative],
            "trial-dir": [str(trial.relative_to(cwd))],
            "mlflow-run": [f"runs:/{runs['ddpg'].info.run_id}",
                           "--tracking-uri", f"sqlite:///{cwd}/mlflow.db"]}[form]
    return args, clean_env(HOME=str(cwd))


@pytest.mark.parametrize("form", CHECKPOINT_FORMS)
def test_evaluate_takes_every_form_of_checkpoint_path(smoke_run, form):
    import json

    args, env = _checkpoint_argument(form, smoke_run)
    out = gustwind("evaluate", *args, "--episodes", "1", "--json", cwd=smoke_run[0], env=env)
    assert out.returncode == 0, out.stderr[-2000:]
    verdict = json.loads(out.stdout.strip().splitlines()[-1])
    assert verdict["wind_level"] == 3 and verdict["episodes"] == 1  # the trial's own level


@pytest.mark.parametrize("form", CHECKPOINT_FORMS)
def test_export_takes_every_form_of_checkpoint_path(smoke_run, form):
    cwd = smoke_run[0]
    args, env = _checkpoint_argument(form, smoke_run)
    out = gustwind("export", *args, "--out", f"exported/{form}.pt", cwd=cwd, env=env)
    assert out.returncode == 0, out.stderr[-2000:]
    assert (cwd / "exported" / f"{form}.pt").stat().st_size > 1000


def test_evaluate_missing_checkpoint_is_one_line(tmp_path):
    out = gustwind("evaluate", str(tmp_path / "nope"), "--wind-level", "3", cwd=tmp_path)
    assert out.returncode == 2
    assert out.stderr.strip().count("\n") == 0
    assert "no such file or directory" in out.stderr and "nope" in out.stderr


def test_report_from_the_tracked_runs(smoke_run):
    cwd, _, client, exp, _ = smoke_run
    out = gustwind("report", "smoke", cwd=cwd)
    assert out.returncode == 0, out.stderr[-2000:]
    report = cwd / "reports" / "smoke"
    for name in ("reward_curves_ddpg-D.png", "reward_curves_sac.png", "reward_curves_a3c.png",
                 "reward_curves_ddpg-D_env_steps.png", "reward_curves_sac_env_steps.png",
                 "methods_env_steps.png", "distance.png", "table3.md", "figure12.md"):
        assert (report / name).stat().st_size > 0, name
    fig12 = (report / "figure12.md").read_text()
    assert "| proposed method (D) | 3 | 1 |" in fig12 and "| A3C | 3 | 1 |" in fig12
    table, got_to = (report / "table3.md").read_text().split("## Where each method got to")
    rows = [ln for ln in table.splitlines() if ln.startswith("| ") and "---" not in ln][1:]
    reached = [ln for ln in got_to.splitlines() if ln.startswith("| ") and "---" not in ln][1:]
    assert [r.split("|")[1].strip() for r in reached] == ["proposed method (D)", "SAC", "A3C"]
    for r in reached:  # best return, episodes (>= the 8-episode budget), env steps, seconds
        cells = [c.strip() for c in r.split("|")[3:7]]
        assert all(c != "-" for c in cells), r
        assert int(cells[1]) >= 8 and float(cells[2]) > 0 and float(cells[3]) > 0, r
    assert [r.split("|")[1].strip() for r in rows] == ["proposed method (D)", "SAC", "A3C"]
    assert all("0/1" in r and "not reached" in r for r in rows)  # 8 episodes cannot reach 135
    assert "| 2269 |" in rows[0] and "| 2890 |" in rows[1]  # the paper's column
    parent = client.search_runs([exp.experiment_id], filter_string="tags.role = 'grid'")[0]
    logged = {a.path for a in client.list_artifacts(parent.info.run_id, "report")}
    assert "report/table3.md" in logged and "report/distance.png" in logged
    assert "report/methods_env_steps.png" in logged


def test_one_report_from_two_stores(smoke_run, tmp_path):
    """A grid's methods tracked in two stores (two machines, two sessions) make one report;
    a trial in both is a one-line error naming the two, before anything is written."""
    import shutil

    cwd, _, _, _, by_algorithm = smoke_run
    stores = {}
    for name, dropped in (("ddpg", ("sac", "a3c")), ("rest", ("ddpg",)), ("all", ())):
        path = tmp_path / f"{name}.db"
        shutil.copy(cwd / "mlflow.db", path)
        copy = MlflowClient(f"sqlite:///{path}")
        for algorithm in dropped:
            copy.delete_run(by_algorithm[algorithm].info.run_id)
        stores[name] = f"sqlite:///{path}"
    out = gustwind("report", "smoke", "--tracking-uri", stores["ddpg"], "--tracking-uri",
                   stores["rest"], "--out", str(tmp_path / "two"),
                   "--reward-marks", "standard=117,reshaped=100", cwd=tmp_path)
    assert out.returncode == 0, out.stderr[-2000:]
    # each method at its own reward's mark: D reshaped, SAC and A3C on the standard reward
    marked = (tmp_path / "two" / "table3_marks.md").read_text()
    for row in ("| proposed method (D) | reshaped | 100 | 1 | 0/1 |", "| SAC | standard | 117 | 1 | 0/1 |",
                "| A3C | standard | 117 | 1 | 0/1 |"):
        assert row in marked, marked
    fig12 = (tmp_path / "two" / "figure12.md").read_text()
    for row in ("| proposed method (D) | 3 | 1 |", "| SAC | 3 | 1 |", "| A3C | 3 | 1 |"):
        assert row in fig12, fig12
    table = (tmp_path / "two" / "table3.md").read_text().split("## Where each method got to")[0]
    assert [ln.split("|")[1].strip() for ln in table.splitlines()
            if ln.startswith("| ") and "---" not in ln][1:] == ["proposed method (D)", "SAC", "A3C"]
    for stores_given, marks, words in (
            ((stores["ddpg"], stores["all"]), "standard=117",
             "trial ddpg-D / wind 3 / seed 0 is in two stores"),
            ((stores["ddpg"], stores["ddpg"]), "standard=117", "a store is given twice"),
            ((stores["ddpg"], stores["rest"]), "standard=117",
             "--reward-marks: no mark for reward 'reshaped' of ddpg-D"),
            ((stores["all"],), "standard=1e999", "--reward-marks: expected REWARD=RETURN"),
            ((stores["all"],), "walking=100", "--reward-marks: unknown reward 'walking'")):
        out = gustwind("report", "smoke", *[a for uri in stores_given for a in ("--tracking-uri", uri)],
                       "--reward-marks", marks, "--out", str(tmp_path / "dup"), cwd=tmp_path)
        assert out.returncode == 2 and out.stderr.strip().count("\n") == 0, out.stderr
        assert words in out.stderr, out.stderr
        assert not (tmp_path / "dup").exists()


def test_unreachable_tracking_server_fails_before_training(tmp_path):
    from gw_exp_helpers import free_port

    port = free_port()  # nothing listens there
    out = gustwind("train", SMOKE, "--local", "--tracking-uri", f"http://127.0.0.1:{port}",
                   cwd=tmp_path, timeout=120)
    assert out.returncode == 2
    errors = [ln for ln in out.stderr.splitlines() if ln.startswith("gustwind: error:")]
    assert len(errors) == 1 and f"127.0.0.1:{port}" in errors[0] and "cannot reach" in errors[0]
    assert "Ray" not in out.stdout and not (tmp_path / "runs").exists()
