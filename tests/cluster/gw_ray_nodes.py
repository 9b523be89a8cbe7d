"""A real multi-node Ray cluster on 127.0.0.1 for tests and benchmarks.

Each node is a `ray start --block` child process with its own free ports and worker-port
range; each node has its own short temp dir (Unix socket paths must stay under 107 bytes; a shared one lets one node's runtime-env agent delete the job working dir the other uses).
All commands of the cluster run with the same RAY_AUTH_MODE=token and one random token
in RAY_AUTH_TOKEN, so nothing reads or writes ~/.ray/auth_token. Teardown signals the
`ray start` processes by PID (SIGTERM makes `ray start --block` stop its own node's
processes), then kills whatever of their process groups is left, and never uses the Ray
CLI's stop subcommand (which would end every Ray process on the machine, other people's too).
"""

from __future__ import annotations

import json
import os
import secrets
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
import urllib.request
from contextlib import closing
from dataclasses import dataclass, field
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parents[2]
VENV_BIN = Path(sys.executable).parent
RAY = str(VENV_BIN / "ray")

#: Environment variable naming the node a process belongs to (head, worker1, ...).
NODE_MARKER = "GW_NODE"

#: Object store per node: small, the tests move little data; Ray's minimum is 75 MiB.
OBJECT_STORE_BYTES = 150 * 1024**2


def free_port(avoid=()) -> int:
    """A port free now (the OS's choice), not one of ``avoid``: Ray refuses a node whose
    component ports fall inside its own worker-port range or repeat."""
    for _ in range(100):
        with closing(socket.socket(socket.AF_INET, socket.SOCK_STREAM)) as s:
            s.bind(("127.0.0.1", 0))
            port = s.getsockname()[1]
        if port not in avoid:
            return port
    raise RuntimeError("no free port outside the excluded ones")


def _free_port_range(width: int, avoid=()) -> int:
    """Start of `width` consecutive ports that are free now (checked, not guaranteed later)
    and none of ``avoid``."""
    rng = secrets.SystemRandom()
    for _ in range(200):
        start = rng.randrange(30000, 60000 - width)
        ok = not any(p in avoid for p in range(start, start + width))
        for port in range(start, start + width) if ok else ():
            with closing(socket.socket(socket.AF_INET, socket.SOCK_STREAM)) as s:
                try:
                    s.bind(("127.0.0.1", port))
                except OSError:
                    ok = False
                    break
        if ok:
            return start
    raise RuntimeError("no free port range found")


@dataclass
class LocalRayCluster:
    """Head plus `num_workers` worker nodes, each with `cpus_per_node` logical CPUs."""

    num_workers: int = 1
    cpus_per_node: int = 1
    #: Logical CPUs of the head (None: cpus_per_node); 0 keeps every trial off the head, as
    #: cluster/aws.yaml's head, so that a test can take away the node a trial runs on.
    head_cpus: int | None = None
    extra_env: dict = field(default_factory=dict)
    #: Folders the worker nodes must not see: each worker's `ray start` runs in its own
    #: mount namespace (unshare --mount, root) with an empty private tmpfs over each, as a
    #: worker on another machine would not see the head's local disk.
    hidden_from_workers: list = field(default_factory=list)

    def __post_init__(self):
        self.temp_dir = Path(tempfile.mkdtemp(prefix="gwr", dir="/tmp"))
        self.token = secrets.token_hex(16)
        self.gcs_port = free_port()
        self.dashboard_port = free_port()
        self.procs: list[subprocess.Popen] = []
        self.log_paths: list[Path] = []
        self.node_names: list[str] = []
        self.killed: set[str] = set()  # nodes taken away by kill_node

    # Every process of this cluster (nodes, `ray job` CLI, drivers) gets this environment.
    @property
    def env(self) -> dict:
        env = dict(os.environ)
        for key in ("RAY_ADDRESS", "RAY_AUTH_TOKEN_PATH"):
            env.pop(key, None)
        env.update(
            RAY_AUTH_MODE="token",
            RAY_AUTH_TOKEN=self.token,
            PATH=f"{VENV_BIN}{os.pathsep}{env.get('PATH', '')}",
            RAY_USAGE_STATS_ENABLED="0",
            # One BLAS/torch thread per process: the machine has 2 cores for everything.
            OMP_NUM_THREADS="1",
            MKL_NUM_THREADS="1",
        )
        env.update(self.extra_env)
        return env

    @property
    def gcs_address(self) -> str:
        return f"127.0.0.1:{self.gcs_port}"

    @property
    def dashboard_url(self) -> str:
        return f"http://127.0.0.1:{self.dashboard_port}"

    def _node_args(self, index: int, taken=()) -> list[str]:
        """``ray start`` arguments of node ``index``: its worker-port range, then component
        ports outside it, all distinct from every port given to a node of this cluster so
        far and from ``taken`` (Ray refuses a node whose ports overlap; a port the OS calls
        free may lie in a range that no process has bound yet)."""
        avoid = self._assigned
        avoid.update(taken)
        worker_ports = _free_port_range(40, avoid)
        avoid.update(range(worker_ports, worker_ports + 40))

        def port() -> int:
            p = free_port(avoid)
            avoid.add(p)
            return p

        cpus = self.cpus_per_node if index or self.head_cpus is None else self.head_cpus
        return [
            "--block",
            "--node-ip-address=127.0.0.1",
            f"--num-cpus={cpus}",
            "--num-gpus=0",
            f"--object-store-memory={OBJECT_STORE_BYTES}",
            f"--node-manager-port={port()}",
            f"--object-manager-port={port()}",
            f"--dashboard-agent-listen-port={port()}",
            f"--dashboard-agent-grpc-port={port()}",
            f"--runtime-env-agent-port={port()}",
            f"--metrics-export-port={port()}",
            f"--min-worker-port={worker_ports}",
            f"--max-worker-port={worker_ports + 39}",
            "--disable-usage-stats",
            f"--temp-dir={self.temp_dir / f'n{index}'}",
            f"--resources={json.dumps({f'gw_node_{index}': 1})}",
        ]

    def _spawn(self, args: list[str], name: str) -> None:
        log = self.temp_dir / f"{name}.log"
        self.log_paths.append(log)
        command = [RAY, "start", *args]
        if name.startswith("worker") and self.hidden_from_workers:
            import shlex

            mounts = " && ".join(f"mkdir -p {shlex.quote(str(d))} && mount -t tmpfs tmpfs "
                                 f"{shlex.quote(str(d))}" for d in self.hidden_from_workers)
            command = ["unshare", "--mount", "--propagation", "private", "sh", "-c",
                       f"{mounts} && exec {shlex.join(command)}"]
        # Every process of the node (raylet, workers, actors) inherits its GW_NODE marker.
        env = {**self.env, NODE_MARKER: name}
        with open(log, "w") as out:
            self.procs.append(
                subprocess.Popen(
                    command, env=env, stdout=out, stderr=subprocess.STDOUT,
                    cwd=REPO_ROOT, start_new_session=True,
                )
            )
        self.node_names.append(name)

    def start(self, timeout_s: float = 120.0) -> "LocalRayCluster":
        self._assigned = {self.gcs_port, self.dashboard_port}
        client_port = free_port(self._assigned)
        head = [
            "--head",
            f"--port={self.gcs_port}",
            "--include-dashboard=true",
            "--dashboard-host=127.0.0.1",
            f"--dashboard-port={self.dashboard_port}",
            f"--ray-client-server-port={client_port}",
            *self._node_args(0, taken={self.gcs_port, self.dashboard_port, client_port}),
        ]
        self._spawn(head, "head")
        self.wait_for_nodes(1, timeout_s)
        for i in range(1, self.num_workers + 1):
            self._spawn([f"--address={self.gcs_address}", *self._node_args(i)], f"worker{i}")
        self.wait_for_nodes(1 + self.num_workers, timeout_s)
        return self

    def add_worker(self, timeout_s: float = 120.0) -> str:
        """Start one more worker node (e.g. in place of a lost one); returns its name."""
        index = len(self.node_names)
        name = f"worker{index}"
        self._spawn([f"--address={self.gcs_address}", *self._node_args(index)], name)
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:  # its own resource names it among the alive nodes
            self._check_running()
            try:
                if any(f"gw_node_{index}" in (n.get("resources_total") or {})
                       for n in self.alive_nodes()):
                    return name
            except Exception:  # noqa: BLE001 - the dashboard is busy: ask again
                pass
            time.sleep(0.5)
        raise TimeoutError(f"node {name} not alive after {timeout_s} s; logs in {self.temp_dir}")

    def node_pids(self, name: str) -> list[int]:
        """PIDs of every process of node ``name`` (its `ray start`, raylet, workers)."""
        return self._pids_with(f"{NODE_MARKER}={name}".encode())

    def kill_node(self, name: str) -> list[int]:
        """Take node ``name`` away at once, as a preempted machine goes: SIGKILL every process
        of it, nothing shut down in order. Returns the PIDs killed."""
        pids = self.node_pids(name)
        self.killed.add(name)
        for pid in pids:
            try:
                os.kill(pid, signal.SIGKILL)
            except (ProcessLookupError, PermissionError):
                pass
        return pids

    def _api(self, path: str, data: bytes | None = None) -> dict:
        req = urllib.request.Request(self.dashboard_url + path, data=data)
        req.add_header("Authorization", f"Bearer {self.token}")
        with urllib.request.urlopen(req, timeout=10) as resp:
            return json.loads(resp.read())

    def alive_nodes(self) -> list[dict]:
        """Alive nodes, from the dashboard's state API (no ray.init in the test process)."""
        nodes = self._api("/api/v0/nodes?limit=100")["data"]["result"]["result"]
        return [n for n in nodes if n["state"] == "ALIVE"]

    def list_actors(self, class_name_suffix: str = "") -> list[dict]:
        """Every actor of the cluster, dead ones included (GCS keeps them), from the state API."""
        actors = self._api("/api/v0/actors?limit=10000&detail=1")["data"]["result"]["result"]
        return [a for a in actors if a["class_name"].endswith(class_name_suffix)]

    def _check_running(self) -> None:
        """Every node's `ray start` still runs (those taken away by kill_node aside)."""
        for proc, log, name in zip(self.procs, self.log_paths, self.node_names):
            if name not in self.killed and proc.poll() is not None:
                raise RuntimeError(f"ray start exited with {proc.returncode}:\n{log.read_text()[-3000:]}")

    def wait_for_nodes(self, count: int, timeout_s: float) -> None:
        deadline = time.monotonic() + timeout_s
        last_error = None
        while time.monotonic() < deadline:
            self._check_running()
            try:
                if len(self.alive_nodes()) >= count:
                    return
            except Exception as e:  # the dashboard is still coming up
                last_error = e
            time.sleep(0.5)
        raise TimeoutError(f"{count} Ray nodes not alive after {timeout_s} s ({last_error}); logs in {self.temp_dir}")

    def ray_cli(self, *args: str, timeout_s: float = 600.0, cwd: Path = REPO_ROOT) -> subprocess.CompletedProcess:
        """A `ray ...` CLI command against this cluster (same auth mode and token)."""
        env = self.env
        env["RAY_ADDRESS"] = self.dashboard_url
        return subprocess.run(
            [RAY, *args], env=env, cwd=cwd, capture_output=True, text=True, timeout=timeout_s,
        )

    def stop(self) -> None:
        for proc in reversed(self.procs):
            if proc.poll() is None:
                proc.send_signal(signal.SIGTERM)
        deadline = time.monotonic() + 30
        for proc in reversed(self.procs):
            try:
                proc.wait(timeout=max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                pass
            # `ray start --block` ran in its own session: end whatever of it is left, by group.
            try:
                os.killpg(proc.pid, signal.SIGKILL)
            except (ProcessLookupError, PermissionError):
                pass
        self._kill_leftovers()
        shutil.rmtree(self.temp_dir, ignore_errors=True)

    def leftover_pids(self) -> list[int]:
        """PIDs of processes started for this cluster: they inherited its unique token."""
        return self._pids_with(f"RAY_AUTH_TOKEN={self.token}".encode())

    def _pids_with(self, marker: bytes) -> list[int]:
        """PIDs of processes of this cluster whose environment holds ``marker``."""
        token = f"RAY_AUTH_TOKEN={self.token}".encode()
        pids = []
        for pid_dir in Path("/proc").iterdir():
            if not pid_dir.name.isdigit() or int(pid_dir.name) == os.getpid():
                continue
            try:
                environ = (pid_dir / "environ").read_bytes()
            except OSError:
                continue
            variables = environ.split(b"\0")
            if token in variables and marker in variables:
                pids.append(int(pid_dir.name))
        return pids

    def _kill_leftovers(self) -> None:
        for pid in self.leftover_pids():
            try:
                os.kill(pid, signal.SIGKILL)
            except (ProcessLookupError, PermissionError):
                pass

    def __enter__(self) -> "LocalRayCluster":
        try:
            return self.start()
        except BaseException:
            self.stop()
            raise

    def __exit__(self, *exc) -> None:
        self.stop()
