"""Helpers for the experiment tests (not a conftest: other areas have theirs): run the real `gustwind` console script in a temp dir."""
import os
import pathlib
import socket
import subprocess
import sys


ROOT = pathlib.Path(__file__).resolve().parents[2]
GUSTWIND = str(pathlib.Path(sys.executable).parent / "gustwind")
SMOKE = str(ROOT / "experiments" / "smoke.yaml")


def clean_env(**extra) -> dict:
    """The test process's env without anything that would point at another store or cluster."""
    env = {k: v for k, v in os.environ.items()
           if k not in ("MLFLOW_TRACKING_URI", "RAY_ADDRESS", "MLFLOW_EXPERIMENT_NAME")}
    env.update(extra)
    return env


def gustwind(*args, cwd, timeout=600, env=None) -> subprocess.CompletedProcess:
    return subprocess.run([GUSTWIND, *args], cwd=cwd, capture_output=True, text=True,
                          timeout=timeout, env=env or clean_env())


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


