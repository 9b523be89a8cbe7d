"""Shared storage on a multi-node cluster: a storage path only the head sees fails before any
trial starts, naming the setting and the fix; a path every node sees runs.

The worker node's `ray start` runs in its own mount namespace with an empty private tmpfs
over the head-only folder (gw_ray_nodes.LocalRayCluster.hidden_from_workers, `unshare
--mount`, root), so it cannot see the files the head writes there, as a worker on another
machine cannot see the head's local disk.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import pytest

from gw_ray_nodes import LocalRayCluster
from test_cluster_two_node import _entrypoint, _env_runner_actors, _experiment, _logs, _submit, _wait_for_job

pytestmark = pytest.mark.slow

#: A folder of the head's disk that the worker node does not see.
HEAD_ONLY = Path(tempfile.gettempdir()) / f"gw-head-only-{os.getpid()}"


@pytest.fixture(scope="module")
def cluster():
    HEAD_ONLY.mkdir(parents=True, exist_ok=True)
    with LocalRayCluster(num_workers=1, cpus_per_node=2, hidden_from_workers=[HEAD_ONLY]) as c:
        yield c
    assert not c.leftover_pids()


def test_a_storage_path_the_worker_cannot_see_fails_before_any_trial(cluster, tmp_path):
    tracking_uri = f"sqlite:///{tmp_path / 'mlflow.db'}"
    experiment = _experiment(tmp_path, "storage-head-only", {"episodes": 2}, num_env_runners=1)
    job_id = _submit(cluster, _entrypoint(experiment, HEAD_ONLY / "runs"), tracking_uri)
    status = _wait_for_job(cluster, job_id, timeout_s=180)
    logs = _logs(cluster, job_id)
    assert status == "FAILED", logs[-4000:]
    assert f"--storage {HEAD_ONLY / 'runs'}: 1 of the cluster's 2 nodes cannot see it" in logs, logs[-4000:]
    assert "--storage s3://" in logs and "NFS" in logs
    assert not _env_runner_actors(cluster, job_id), "no trial may start on unshared storage"


def test_a_storage_path_every_node_sees_runs(cluster, tmp_path):
    tracking_uri = f"sqlite:///{tmp_path / 'mlflow.db'}"
    experiment = _experiment(tmp_path, "storage-shared", {"episodes": 2}, num_env_runners=1)
    job_id = _submit(cluster, _entrypoint(experiment, tmp_path / "runs"), tracking_uri)
    status = _wait_for_job(cluster, job_id, timeout_s=600)
    assert status == "SUCCEEDED", _logs(cluster, job_id)[-4000:]
    assert list((tmp_path / "runs" / "storage-shared").glob("*/*/checkpoint_*"))
