"""A real two-node Ray cluster on 127.0.0.1: `ray job submit` of an experiment, env runners on
both nodes, runs in the MLflow store; and fault tolerance (an env runner killed mid-training).

The nodes are `ray start --block` child processes with token auth (gw_ray_nodes), stopped by
PID. Jobs are sent exactly as docs/cluster.md tells users: `ray job submit --working-dir .
--runtime-env-json '{"env_vars": {"MLFLOW_TRACKING_URI": ...}}' -- gustwind train ...`.
"""

from __future__ import annotations

import json
import os
import re
import signal
import time
from pathlib import Path

import pytest
import yaml

from gw_ray_nodes import REPO_ROOT, LocalRayCluster

pytestmark = pytest.mark.slow

#: Each node advertises this many logical CPUs (the machine has 2 cores for everything).
CPUS_PER_NODE = 2
#: Leave-behind files of a run that the job upload must skip.
UPLOAD_EXCLUDES = [".git", ".venv", "mlflow.db", "mlruns", "mlartifacts", "ray_results", "runs", "**/__pycache__"]


#: Per-iteration metric the tracker logs (value = training iteration, step = episodes).
ITERATION_METRIC = "train/iteration"
#: Per-episode metric (step = episode number 1, 2, ...): a gap would be a lost episode.
EPISODE_METRIC = "episode/return"
#: Env runners per trial: with 2 nodes x 2 CPUs, the main process (1 CPU) plus 3 runners
#: (1 CPU each) fill both nodes, so whatever node the main process gets, each node holds
#: at least one env runner.
NUM_ENV_RUNNERS = 3
#: Budget of the fault-tolerance run: long enough that the kill lands mid-training.
FAULT_ENV_STEPS = 600


def _experiment(tmp_path: Path, name: str, budget: dict, num_env_runners: int = NUM_ENV_RUNNERS) -> Path:
    """experiments/smoke.yaml with its DDPG (variant D) only, on remote env runners.

    The smoke file samples in the trial's own process (num_env_runners 0) so that it runs
    on one laptop core; on a cluster the point is remote env runners, so this sets them.
    Everything else (settings, checkpoints, evaluation, tracking) is the smoke file's.
    """
    exp = yaml.safe_load((REPO_ROOT / "experiments" / "smoke.yaml").read_text())
    exp.pop("local", None)
    exp["name"] = name
    exp["algorithms"] = [a for a in exp["algorithms"] if a["name"] == "ddpg"]
    exp["env_runners"] = {"num_env_runners": num_env_runners, "num_cpus_per_env_runner": 1}
    exp["budget"] = budget
    exp.setdefault("resources", {})["max_concurrent_trials"] = 1
    exp["evaluation"] = {"episodes": 1, "video": False}
    path = tmp_path / f"{name}.yaml"
    path.write_text(yaml.safe_dump(exp, sort_keys=False))
    return path


def _entrypoint(experiment: Path, storage: Path) -> list[str]:
    return ["gustwind", "train", str(experiment), "--storage", str(storage)]


@pytest.fixture(scope="module")
def cluster():
    with LocalRayCluster(num_workers=1, cpus_per_node=CPUS_PER_NODE) as c:
        yield c
    assert not c.leftover_pids(), f"processes of the test cluster outlived its teardown: {c.leftover_pids()}"


def _submit(cluster: LocalRayCluster, entrypoint: list[str], tracking_uri: str) -> str:
    runtime_env = {"env_vars": {"MLFLOW_TRACKING_URI": tracking_uri}, "excludes": UPLOAD_EXCLUDES}
    r = cluster.ray_cli(
        "job", "submit", "--no-wait", "--working-dir", ".",
        "--runtime-env-json", json.dumps(runtime_env), "--", *entrypoint, timeout_s=120,
    )
    assert r.returncode == 0, r.stdout + r.stderr
    m = re.search(r"(raysubmit_\w+)", r.stdout + r.stderr)
    assert m, r.stdout + r.stderr
    return m.group(1)


def _job_status(cluster: LocalRayCluster, job_id: str) -> str:
    return cluster._api(f"/api/jobs/{job_id}")["status"]


def _wait_for_job(cluster: LocalRayCluster, job_id: str, timeout_s: float) -> str:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        status = _job_status(cluster, job_id)
        if status in ("SUCCEEDED", "FAILED", "STOPPED"):
            return status
        time.sleep(2.0)
    cluster.ray_cli("job", "stop", job_id, timeout_s=60)
    raise TimeoutError(f"job {job_id} not finished after {timeout_s} s:\n{_logs(cluster, job_id)[-4000:]}")


def _logs(cluster: LocalRayCluster, job_id: str) -> str:
    return cluster.ray_cli("job", "logs", job_id, timeout_s=60).stdout


def _env_runner_actors(cluster: LocalRayCluster, job_id: str | None = None) -> list[dict]:
    actors = cluster.list_actors(class_name_suffix="EnvRunner")
    if job_id is not None:
        job_hex = cluster._api(f"/api/jobs/{job_id}").get("driver_info", {}) or {}
        job_hex = job_hex.get("id")
        if job_hex:
            actors = [a for a in actors if a["job_id"] == job_hex]
    return actors


def _mlflow_runs(tracking_uri: str) -> list:
    """Every run in the store. Opened as gustwind opens it (under the store's lock), since
    polling a job's store that does not exist yet would otherwise race the job's creation of
    its tables (MLflow's race; tests/experiments/test_tracking_store.py)."""
    import mlflow

    from gustrun.tracking import check_reachable

    check_reachable(tracking_uri)
    client = mlflow.MlflowClient(tracking_uri=tracking_uri)
    runs = []
    for exp in client.search_experiments():
        runs += client.search_runs([exp.experiment_id])
    return runs


def _metric_steps(tracking_uri: str, run_id: str, key: str) -> list[int]:
    import mlflow

    client = mlflow.MlflowClient(tracking_uri=tracking_uri)
    return sorted(m.step for m in client.get_metric_history(run_id, key))


def _metric_values(tracking_uri: str, run_id: str, key: str) -> list[float]:
    """Values of a metric in step order."""
    import mlflow

    client = mlflow.MlflowClient(tracking_uri=tracking_uri)
    return [m.value for m in sorted(client.get_metric_history(run_id, key), key=lambda m: (m.step, m.timestamp))]


def test_experiment_runs_on_both_nodes_and_lands_in_mlflow(cluster, tmp_path):
    nodes = {n["node_id"] for n in cluster.alive_nodes()}
    assert len(nodes) == 2
    tracking_uri = f"sqlite:///{tmp_path / 'mlflow.db'}"
    smoke = yaml.safe_load((REPO_ROOT / "experiments" / "smoke.yaml").read_text())
    experiment = _experiment(tmp_path, "cluster-smoke", smoke["budget"])
    job_id = _submit(cluster, _entrypoint(experiment, tmp_path / "runs"), tracking_uri)
    status = _wait_for_job(cluster, job_id, timeout_s=400)
    logs = _logs(cluster, job_id)
    assert status == "SUCCEEDED", logs[-6000:]

    runners = _env_runner_actors(cluster, job_id)
    assert runners, "no env runner actors were recorded by the cluster's state API"
    runner_nodes = {a["node_id"] for a in runners}
    assert runner_nodes == nodes, f"env runners ran on {len(runner_nodes)} of the 2 nodes: {runners}"

    runs = _mlflow_runs(tracking_uri)
    assert runs, f"no MLflow run in {tracking_uri}"
    assert all(r.info.status == "FINISHED" for r in runs), [r.info.status for r in runs]
    trial_runs = [r for r in runs if ITERATION_METRIC in r.data.metrics]
    assert len(trial_runs) == 1, f"expected the one DDPG trial's run with metrics, got {len(trial_runs)}"
    assert trial_runs[0].data.metrics["train/episodes"] >= smoke["budget"]["episodes"]


def test_killed_env_runner_does_not_stop_training(cluster, tmp_path):
    tracking_uri = f"sqlite:///{tmp_path / 'mlflow.db'}"
    experiment = _experiment(tmp_path, "cluster-fault", {"env_steps": FAULT_ENV_STEPS, "iteration_env_steps": 50})
    job_id = _submit(cluster, _entrypoint(experiment, tmp_path / "runs"), tracking_uri)

    # Mid-training: the run has logged at least one iteration and the job still runs.
    deadline = time.monotonic() + 300
    run = None
    while time.monotonic() < deadline and _job_status(cluster, job_id) in ("PENDING", "RUNNING"):
        try:
            runs = [r for r in _mlflow_runs(tracking_uri) if _metric_steps(tracking_uri, r.info.run_id, ITERATION_METRIC)]
        except Exception:  # the job has not created the store yet
            runs = []
        if runs:
            run = runs[0]
            break
        time.sleep(2.0)
    assert run is not None, f"no iteration logged before the job ended:\n{_logs(cluster, job_id)[-4000:]}"

    alive = [a for a in _env_runner_actors(cluster, job_id) if a["state"] == "ALIVE"]
    assert len(alive) >= 2, alive
    victim = alive[0]
    pid = int(victim["pid"])
    # Only ever signal a process of this test's cluster (it inherited the cluster's token).
    assert pid in cluster.leftover_pids(), f"pid {pid} is not a process of this test's cluster"
    killed_after = max(_metric_values(tracking_uri, run.info.run_id, ITERATION_METRIC))
    os.kill(pid, signal.SIGKILL)

    status = _wait_for_job(cluster, job_id, timeout_s=400)
    logs = _logs(cluster, job_id)
    assert status == "SUCCEEDED", logs[-6000:]

    # Training went on past the kill to the full budget, and nothing logged is missing:
    # the per-episode series is numbered 1..N without a gap, N = the episode counter.
    iterations = _metric_values(tracking_uri, run.info.run_id, ITERATION_METRIC)
    assert iterations[-1] > killed_after, (iterations, killed_after)
    env_steps = _metric_values(tracking_uri, run.info.run_id, "train/env_steps")
    assert env_steps[-1] >= FAULT_ENV_STEPS, env_steps
    episodes = _metric_steps(tracking_uri, run.info.run_id, EPISODE_METRIC)
    assert episodes == list(range(1, len(episodes) + 1)), f"episodes missing from the run: {episodes}"
    assert len(episodes) == _metric_values(tracking_uri, run.info.run_id, "train/episodes")[-1]
    # Ray restarted the killed env runner (RLlib's restart_failed_env_runners).
    after = {a["actor_id"]: a for a in _env_runner_actors(cluster, job_id)}
    restarted = after[victim["actor_id"]]
    assert int(restarted.get("num_restarts", 0)) >= 1 or restarted["pid"] != victim["pid"], restarted


def test_trial_too_big_for_the_cluster_fails_naming_the_short_resource(cluster, tmp_path):
    """8 env runners + the main process need 9 CPUs; the two nodes have 4: a clear error, no hang."""
    tracking_uri = f"sqlite:///{tmp_path / 'mlflow.db'}"
    experiment = _experiment(tmp_path, "cluster-too-big", {"episodes": 8}, num_env_runners=8)
    job_id = _submit(cluster, _entrypoint(experiment, tmp_path / "runs"), tracking_uri)
    status = _wait_for_job(cluster, job_id, timeout_s=180)
    logs = _logs(cluster, job_id)
    assert status == "FAILED", logs[-4000:]
    assert re.search(r"trial needs 9 CPUs: main process 1 CPU \+ 8 env runners x 1 CPU; the cluster has 4 CPUs", logs), logs[-4000:]
    assert "num_env_runners" in logs
    assert not _env_runner_actors(cluster, job_id), "no env runner may start for a trial that cannot fit"


def test_the_ray_submit_entry_script_trains_a_file_of_the_synced_checkout(cluster, tmp_path):
    """`ray submit cluster/aws.yaml cluster/submit.py -- FILE OPTIONS`, as far as it runs here.

    `ray submit` copies the script to the head's home and runs `python ~/submit.py ARGS` there
    in the checkout `ray up` synced to ~/gustwind; ssh and the copy need a launched cluster.
    So this test does on this machine, the head of the test cluster, what the head does: a
    home with the copied script and a synced checkout (this repository's packages and the
    experiment file), then that very command, from the home directory. The cluster is named
    by RAY_ADDRESS, which a head leaves unset (the script's "auto" finds its own cluster),
    because other Ray clusters may share this machine."""
    import shutil
    import subprocess
    import sys

    home = tmp_path / "home"
    checkout = home / "gustwind"
    (checkout / "experiments").mkdir(parents=True)
    for package in ("gustrun", "gustwind", "algos"):
        (checkout / package).symlink_to(REPO_ROOT / package)
    _experiment(checkout / "experiments", "cluster-submit", {"episodes": 4}, num_env_runners=1)
    shutil.copy(REPO_ROOT / "cluster" / "submit.py", home / "submit.py")
    env = cluster.env
    env.update(HOME=str(home), RAY_ADDRESS=cluster.gcs_address)
    env.pop("MLFLOW_TRACKING_URI", None)
    out = subprocess.run(
        [sys.executable, str(home / "submit.py"), "experiments/cluster-submit.yaml",
         "--storage", str(tmp_path / "runs")],
        cwd=home, env=env, capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stdout[-4000:] + out.stderr[-4000:]
    assert f"cluster/submit.py: in {checkout}: " in out.stdout
    assert f"gustwind: attached to the Ray cluster at {cluster.gcs_address}" in out.stdout
    # Tracked where the docs say: the checkout's sqlite file, on the head's own disk.
    runs = [r for r in _mlflow_runs(f"sqlite:///{checkout / 'mlflow.db'}") if ITERATION_METRIC in r.data.metrics]
    assert len(runs) == 1 and runs[0].info.status == "FINISHED"
    assert runs[0].data.metrics["train/episodes"] >= 4
    assert list((tmp_path / "runs" / "cluster-submit").glob("*/*/checkpoint_*"))
    # A missing file is one line before anything starts.
    bad = subprocess.run([sys.executable, str(home / "submit.py"), "experiments/nope.yaml"],
                         cwd=home, env=env, capture_output=True, text=True, timeout=60)
    assert bad.returncode == 2
    assert bad.stderr.strip() == ("cluster/submit.py: error: experiments/nope.yaml: no such file "
                                  f"in the checkout ~/gustwind")
