"""Helpers for the experiment tests (not a conftest: other areas have theirs): run the real `gustwind` console script in a temp dir."""
import os
import signal
import pathlib
import socket
import subprocess
import sys


ROOT = pathlib.Path(__file__).resolve().parents[2]
GUSTWIND = str(pathlib.Path(sys.executable).parent / "gustwind")
SMOKE = str(ROOT / "experiments" / "smoke.yaml")
#: The end-to-end tests' tiny learner as an experiment file's ``algorithms:`` block: DDPG
#: variant D, 16-16 nets, learning from 32 env steps (a trial of a few hundred env steps
#: runs in under a minute).
TINY_DDPG = """algorithms:
  - name: ddpg
    variants: [D]
    settings: {actor_hiddens: [16, 16], critic_hiddens: [16, 16], train_batch_size: 16,
               num_steps_sampled_before_learning_starts: 32, updates_per_step: 0.1,
               rollout_fragment_length: 25}
"""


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




def descendants(pid: int) -> list[int]:
    """PIDs of every process below ``pid`` (from /proc; Linux)."""
    children: dict[int, list[int]] = {}
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                with open(f"/proc/{entry}/stat") as f:
                    ppid = int(f.read().rsplit(")", 1)[1].split()[1])
            except (OSError, ValueError, IndexError):
                continue
            children.setdefault(ppid, []).append(int(entry))
    out, todo = [], [pid]
    while todo:
        for child in children.get(todo.pop(), []):
            out.append(child)
            todo.append(child)
    return out


def kill_tree(proc: subprocess.Popen) -> None:
    """SIGKILL the CLI, then every process it had started (its local Ray), by PID."""
    family = descendants(proc.pid)
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=30)
    for pid in family:
        try:
            os.kill(pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
