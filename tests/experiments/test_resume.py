"""`gustwind train --resume` after the CLI is SIGKILLed mid-experiment: the trial continues
from its checkpoint and the tracked metrics go on with no gap and no duplicated step."""
import json
import os
import pathlib
import shutil
import signal
import subprocess
import time

import pytest
from mlflow.tracking import MlflowClient

from gw_exp_helpers import GUSTWIND, clean_env, gustwind, kill_tree

pytestmark = pytest.mark.slow

BUDGET = 40
EXPERIMENT = f"""
name: resume
env: {{wind_levels: [3]}}
algorithms:
  - name: ddpg
    variants: [A]
    settings: {{actor_hiddens: [16, 16], critic_hiddens: [16, 16], train_batch_size: 16,
               num_steps_sampled_before_learning_starts: 32, updates_per_step: 0.1,
               rollout_fragment_length: 25}}
seeds: [0]
budget: {{episodes: {BUDGET}, iteration_env_steps: 50}}
checkpoint: {{every_iterations: 1}}
evaluation: {{episodes: 1, video: false}}
resources: {{local_num_cpus: 1}}
"""


def _results_written(cwd) -> int:
    files = list((cwd / "runs" / "resume").glob("*/ddpg-A_*/result.json"))
    return sum(1 for _ in open(files[0])) if files else 0


def _checkpoints(cwd) -> list:
    return list((cwd / "runs" / "resume").glob("*/ddpg-A_*/checkpoint_*"))


def _named_checkpoint(cwd):
    """The checkpoint the newest experiment state tells a --resume to restore (None: none yet)."""
    from ray.tune.experiment.trial import Trial

    try:
        state = sorted((cwd / "runs" / "resume").glob("*/experiment_state-*.json"))[-1]
        trial_json, run_json = json.loads(state.read_text())["trial_data"][0]
    except (IndexError, ValueError):  # not written yet, or caught mid-write
        return None
    trial = Trial.from_json_state(trial_json, stub=True)
    trial.restore_run_metadata(run_json)
    return pathlib.Path(trial.checkpoint.path) if trial.checkpoint else None


def _episode_steps(client, exp_name):
    exp = client.get_experiment_by_name(exp_name)
    runs = client.search_runs([exp.experiment_id], filter_string="tags.role = 'trial'")
    assert len(runs) == 1, [r.info.run_name for r in runs]  # resumed into the same run
    run = runs[0]
    return run, {key: sorted(m.step for m in client.get_metric_history(run.info.run_id, key))
                 for key in run.data.metrics}


def test_resume_after_sigkill_continues_without_gaps_or_duplicates(tmp_path):
    (tmp_path / "resume.yaml").write_text(EXPERIMENT)
    log = open(tmp_path / "first.log", "w")
    proc = subprocess.Popen([GUSTWIND, "train", "resume.yaml", "--local"], cwd=tmp_path,
                            stdout=log, stderr=subprocess.STDOUT, env=clean_env())
    deadline = time.time() + 400
    try:
        while time.time() < deadline and proc.poll() is None:
            if _results_written(tmp_path) >= 3 and _named_checkpoint(tmp_path):
                break
            time.sleep(0.5)
        assert proc.poll() is None, "finished before it could be killed: raise BUDGET"
        assert _named_checkpoint(tmp_path), "no checkpoint in Tune's state before the deadline"
    finally:
        if proc.poll() is None:
            kill_tree(proc)
        log.close()

    # Replay the race Tune leaves open: it deletes a superseded checkpoint as soon as a newer
    # one is registered but saves the experiment state on its own timer, so the state can
    # name a checkpoint that is gone while a newer one is on disk. Make that so here, whatever
    # the state names: the newest checkpoint moves one index up, and the named one, if it is
    # an older one Tune still kept (the best), goes (the trial must restore the moved one).
    named = _named_checkpoint(tmp_path)
    newest = sorted(_checkpoints(tmp_path))[-1]
    index = int(newest.name.split("_")[1])
    newest.rename(newest.with_name(f"checkpoint_{index + 1:06d}"))
    if named.exists():
        shutil.rmtree(named)

    client = MlflowClient(f"sqlite:///{tmp_path}/mlflow.db")
    _, before = _episode_steps(client, "resume")
    logged_before = len(before["episode/return"])
    assert 0 < logged_before < BUDGET

    out = gustwind("train", "resume.yaml", "--local", "--resume", cwd=tmp_path)
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-3000:]
    assert "(resuming)" in out.stdout
    assert "is gone (deleted by Tune" in out.stdout + out.stderr
    assert "Restored on" not in out.stdout + out.stderr  # Tune's per-trial INFO line
    # Tune restored the trial from a checkpoint: its first iteration after resume is not 1
    first = next(ln for ln in out.stdout.splitlines() if ln.startswith("[ddpg-A_wind3_seed0] iter"))
    assert int(first.split("iter")[1].split()[0]) >= 2, first
    run, after = _episode_steps(client, "resume")
    assert run.info.status == "FINISHED"
    episodes = after["episode/return"]
    assert episodes == list(range(1, len(episodes) + 1))  # no gap, no duplicate
    assert len(episodes) >= BUDGET
    assert episodes[:logged_before] == before["episode/return"]
    for key in ("episode/length", "episode/distance_m"):
        assert after[key] == episodes, key
    for key, steps in after.items():  # iteration metrics: strictly increasing steps
        assert len(steps) == len(set(steps)), key
    assert "eval/distance_m_mean" in run.data.metrics
    # the trial's checkpointed counters continued (Tune restored it, not a fresh start)
    state = json.loads(sorted(_checkpoints(tmp_path))[-1].joinpath("gustrun_trial.json").read_text())
    assert state["episodes"] >= BUDGET

    # Levels added to `evaluation.wind_levels` since: a --resume of the finished grid tests the
    # best checkpoint there, trains nothing more, and keeps the trial's own-level result.
    (tmp_path / "resume.yaml").write_text(EXPERIMENT.replace(
        "evaluation: {episodes: 1, video: false}",
        "evaluation: {episodes: 1, video: false, wind_levels: [3, 6]}"))
    out = gustwind("train", "resume.yaml", "--local", "--resume", cwd=tmp_path)
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-3000:]
    run, again = _episode_steps(client, "resume")
    assert again["episode/return"] == episodes
    for level in (3, 6):
        for name in ("distance_m_mean", "survival_rate", "walking_rate", "ground_share_mean"):
            assert f"eval/level{level}/{name}" in run.data.metrics, (level, name)
    assert run.data.metrics["eval/level3/distance_m_mean"] == run.data.metrics["eval/distance_m_mean"]

    # A larger budget on --resume (here from the command line) continues the finished trial
    # from its last checkpoint, into the same run, with no gap, and evaluates it again.
    out = gustwind("train", "resume.yaml", "--local", "--resume", "--set",
                   f"budget.episodes={BUDGET + 20}", cwd=tmp_path)
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-3000:]
    assert f"the budget grew (episodes {BUDGET} -> {BUDGET + 20})" in out.stdout
    run, longer = _episode_steps(client, "resume")
    assert longer["episode/return"][:len(episodes)] == episodes
    assert longer["episode/return"] == list(range(1, len(longer["episode/return"]) + 1))
    assert len(longer["episode/return"]) >= BUDGET + 20
    assert max(longer["eval/distance_m_mean"]) > max(after["eval/distance_m_mean"])

    # A selection this grid does not hold (another seed, as when a grid is run method by
    # method with --only): --resume refuses in one line before Ray starts, and tracks nothing.
    out = gustwind("train", "resume.yaml", "--local", "--resume", "--seed", "1", cwd=tmp_path)
    assert out.returncode != 0
    assert "holds the 1 selected trials (ddpg-A_wind3_seed1)" in out.stderr, out.stderr[-2000:]
    assert "ddpg-A_wind3_seed0" in out.stderr and "Started a local Ray" not in out.stdout + out.stderr
    _, untouched = _episode_steps(client, "resume")
    assert untouched["episode/return"] == longer["episode/return"]
