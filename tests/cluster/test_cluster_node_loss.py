"""A worker node dies mid-trial, as a preempted spot node does: Tune restarts the trial from
its last checkpoint in the shared storage (``checkpoint.max_failures``, Tune's FailureConfig),
on the node that takes the lost one's place, and the trial goes on with its MLflow run (no
episode missing or logged twice) and its replay buffer.

The real two-node cluster of gw_ray_nodes, shaped like cluster/aws.yaml: a head with 0 CPUs
(it runs the job's driver, as the head runs the experiment's driver there) and one worker
with 2 CPUs, which runs the trial's main process and its env runner. After the trial's first
checkpoints every process of the worker node is SIGKILLed at once (the machine is gone), and
a new worker node joins, as the autoscaler would start one. Storage is a folder both nodes
see (on a real cluster: NFS or a bucket).
"""
from __future__ import annotations

import json
import pickle
import re
import time

import pytest

from gw_ray_nodes import LocalRayCluster
from test_cluster_two_node import (
    EPISODE_METRIC,
    ITERATION_METRIC,
    _entrypoint,
    _experiment,
    _job_status,
    _logs,
    _metric_steps,
    _metric_values,
    _mlflow_runs,
    _submit,
    _wait_for_job,
)

pytestmark = pytest.mark.slow

#: The trial's budget: long enough that the node is lost mid-training, after checkpoints.
ENV_STEPS = 900
#: Iterations logged before the node is taken away (checkpoints are every iteration).
ITERATIONS_BEFORE_LOSS = 3
#: The node that runs the trial (gw_ray_nodes names the first worker so).
WORKER = "worker1"
#: Faster than Ray's defaults (3 s x 5 missed checks) to notice the lost node: the test waits less.
HEALTH_CHECKS = {"RAY_health_check_period_ms": "1000", "RAY_health_check_failure_threshold": "3"}


@pytest.fixture(scope="module")
def cluster():
    with LocalRayCluster(num_workers=1, cpus_per_node=2, head_cpus=0,
                         extra_env=HEALTH_CHECKS) as c:
        yield c
    assert not c.leftover_pids(), f"processes of the test cluster outlived its teardown: {c.leftover_pids()}"


def _actors(cluster, suffix: str) -> list[dict]:
    return cluster.list_actors(class_name_suffix=suffix)


def test_a_lost_worker_node_restarts_the_trial_from_its_checkpoint(cluster, tmp_path):
    tracking_uri = f"sqlite:///{tmp_path / 'mlflow.db'}"
    storage = tmp_path / "runs"
    experiment = _experiment(tmp_path, "node-loss", {"env_steps": ENV_STEPS, "iteration_env_steps": 50},
                             num_env_runners=1)
    spec = experiment.read_text()
    assert "max_failures" not in spec  # the default restarts a trial (2 times)
    job_id = _submit(cluster, _entrypoint(experiment, storage), tracking_uri)

    # Mid-training: checkpoints on disk and iterations logged past the first of them.
    deadline = time.monotonic() + 400
    run = None
    while time.monotonic() < deadline and _job_status(cluster, job_id) in ("PENDING", "RUNNING"):
        try:
            runs = [r for r in _mlflow_runs(tracking_uri)
                    if len(_metric_steps(tracking_uri, r.info.run_id, ITERATION_METRIC)) >= ITERATIONS_BEFORE_LOSS]
        except Exception:  # the job has not created the store yet
            runs = []
        if runs and list(storage.glob("node-loss/*/*/checkpoint_*")):
            run = runs[0]
            break
        time.sleep(1.0)
    assert run is not None, f"no checkpoint and {ITERATIONS_BEFORE_LOSS} iterations before the job ended:\n{_logs(cluster, job_id)[-4000:]}"

    trials = [a for a in _actors(cluster, "GustTrial") if a["state"] == "ALIVE"]
    assert len(trials) == 1, trials
    lost_node = trials[0]["node_id"]
    head = next(n["node_id"] for n in cluster.alive_nodes() if n["is_head_node"])
    assert lost_node != head
    steps_before = _metric_values(tracking_uri, run.info.run_id, "train/env_steps")[-1]
    pids = cluster.kill_node(WORKER)
    assert int(trials[0]["pid"]) in pids, "the trial's process was not one of the killed node's"
    # The checkpoints the lost node left (Tune deletes superseded ones once the trial goes on).
    left = {str(c): json.loads((c / "gustrun_trial.json").read_text())
            for c in storage.glob("node-loss/*/*/checkpoint_*") if (c / "gustrun_trial.json").exists()}
    cluster.add_worker()  # the autoscaler's replacement

    status = _wait_for_job(cluster, job_id, timeout_s=600)
    logs = _logs(cluster, job_id)
    (tmp_path / "job.log").write_text(logs)
    assert status == "SUCCEEDED", logs[-6000:]

    # Tune restarted the trial from a checkpoint it had saved before the loss, on the new node.
    assert re.search(r"\] failed: its process or node was lost", logs), logs[-6000:]  # what went wrong, in one line
    restart = re.search(r"\] restarting from (\S+/checkpoint_\d+) \(failure 1; FailureConfig\)", logs)
    assert restart, logs[-6000:]
    assert restart.group(1) in left, (restart.group(1), sorted(left))
    state = left[restart.group(1)]
    assert 0 < state["env_steps"] <= steps_before
    alive_now = {n["node_id"] for n in cluster.alive_nodes()}
    assert lost_node not in alive_now
    later = [a for a in _actors(cluster, "GustTrial") if a["node_id"] != lost_node]
    assert later and all(a["node_id"] in alive_now and a["node_id"] != head for a in later), later

    # One MLflow run for the trial, finished, with every episode once: 1..N without a gap or
    # a duplicate, N the episode counter, and the budget reached.
    runs = [r for r in _mlflow_runs(tracking_uri) if r.data.tags.get("role") == "trial"]
    assert [r.info.run_id for r in runs] == [run.info.run_id]
    assert runs[0].info.status == "FINISHED"
    episodes = _metric_steps(tracking_uri, run.info.run_id, EPISODE_METRIC)
    assert episodes == list(range(1, len(episodes) + 1)), f"episodes missing or twice: {episodes}"
    assert len(episodes) == _metric_values(tracking_uri, run.info.run_id, "train/episodes")[-1]
    iterations = _metric_steps(tracking_uri, run.info.run_id, ITERATION_METRIC)
    assert len(iterations) == len(set(iterations))
    env_steps = _metric_values(tracking_uri, run.info.run_id, "train/env_steps")
    assert env_steps[-1] >= ENV_STEPS and env_steps == sorted(env_steps)

    # The replay buffer came back: the trial's last checkpoint holds every transition it
    # sampled, those before the restored checkpoint too (an empty buffer at the restart
    # would hold only the env steps sampled since).
    last = max(storage.glob("node-loss/*/*/checkpoint_*"), key=lambda p: int(p.name.split("_")[1]))
    final = json.loads((last / "gustrun_trial.json").read_text())
    with open(last / "algorithm_state.pkl", "rb") as fh:
        buffer = pickle.load(fh)["ddpg_replay_buffer"]
    assert final["env_steps"] >= ENV_STEPS
    assert buffer["total_added"] == final["env_steps"], (buffer["total_added"], final["env_steps"], state["env_steps"])
    assert buffer["total_added"] > final["env_steps"] - state["env_steps"]
