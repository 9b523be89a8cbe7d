"""MLflow tracking of an experiment, done in the Tune driver process.

Where: a Tune :class:`TrackingCallback` in the driver (``gustwind train``) receives every
trial's result and writes it with ``MlflowClient.log_batch`` (one call per result, chunks of
1000), so the trials themselves never talk to MLflow. Locally the driver is the CLI; on a
cluster it is the ``ray job submit`` entrypoint on the head node. Either way only the
driver needs to reach the tracking URI.

Layout: one MLflow experiment per experiment file (its ``name``), one parent run per
``gustwind train`` invocation of it (tag ``role=grid``), one child run per trial, named
``<method> / wind <level> / seed <seed>``, tagged algorithm, variant, method, wind_level,
seed, code_version (git sha), trial, trial_id, grid_dir. Params: the trial's resolved spec
(``spec.*``) and the full RLlib AlgorithmConfig (``rllib.*``). Metrics, step = episodes:
the per-episode series (``episode/return``, ``episode/length``, ``episode/distance_m``) at
their own episode numbers, the rest (``train/``, ``env/``, ``explore/``, ``her/``,
``reward_term/``, ``loss/``, ``time/``) at the iteration's last episode.

Resume: the parent and child runs are found again by tags; each child run's last logged
step per metric is read back and anything at or below it is skipped, so a trial that
restarts from an older checkpoint neither duplicates nor loses steps.
"""
from __future__ import annotations

import json
import math
import os
import subprocess
import time
import urllib.error
import urllib.request
from typing import Any, Optional

from ray import tune

from gustrun import metric_names as N
from gustrun.rllib_config import build_rllib_config
from gustrun.schema import TrialSpec

#: MLflow 3's own default, spelled out: a sqlite store in the working directory.
DEFAULT_TRACKING_URI = "sqlite:///mlflow.db"
#: Most metrics (and params) MLflow accepts in one log_batch call.
_BATCH_METRICS = 1000
_BATCH_PARAMS = 100
#: Longest param value MLflow 3 stores.
_PARAM_MAX_CHARS = 6000


class TrackingError(RuntimeError):
    """The tracking store cannot be used; the message says which URI and what to do."""


def resolve_tracking_uri(flag: Optional[str] = None) -> str:
    """--tracking-uri, else MLFLOW_TRACKING_URI, else sqlite:///mlflow.db (made absolute)."""
    uri = flag or os.environ.get("MLFLOW_TRACKING_URI") or DEFAULT_TRACKING_URI
    if uri.startswith("sqlite:///") and not uri.startswith("sqlite:////"):
        # Relative sqlite paths are relative to the cwd: pin them now, before Ray starts.
        uri = "sqlite:///" + os.path.abspath(uri[len("sqlite:///"):])
    elif "://" not in uri:  # a bare directory means a file store
        uri = "file://" + os.path.abspath(uri)
    return uri


def check_reachable(uri: str, timeout_s: float = 5.0) -> None:
    """Raise TrackingError unless ``uri`` can be written to; quick, before training starts."""
    from gustrun.console import runnable

    fix = (f"start the server ({runnable('mlflow')} server --host 127.0.0.1 --port 5000), fix "
           "--tracking-uri / MLFLOW_TRACKING_URI, or leave both unset for the local "
           "sqlite:///mlflow.db")
    if uri.startswith(("http://", "https://")):
        url = uri.rstrip("/") + "/api/2.0/mlflow/experiments/search?max_results=1"
        try:
            with urllib.request.urlopen(url, timeout=timeout_s) as reply:
                reply.read(1)
        except urllib.error.HTTPError as e:
            if e.code in (401, 403):
                return  # reachable; credentials are MLflow's business (MLFLOW_TRACKING_TOKEN)
            raise TrackingError(f"tracking URI {uri}: the server answered HTTP {e.code}; "
                                f"is it an MLflow tracking server? Fix: {fix}") from None
        except (urllib.error.URLError, OSError) as e:
            reason = getattr(e, "reason", e)
            raise TrackingError(f"tracking URI {uri}: cannot reach the MLflow server ({reason}). "
                                f"Fix: {fix}") from None
        return
    if uri.startswith("sqlite:///"):
        directory = os.path.dirname(uri[len("sqlite:///"):]) or "."
        if not os.path.isdir(directory):
            raise TrackingError(f"tracking URI {uri}: directory {directory} does not exist. "
                                f"Fix: mkdir -p {directory}, or {fix}")
        if not os.access(directory, os.W_OK):
            raise TrackingError(f"tracking URI {uri}: directory {directory} is not writable. Fix: {fix}")
    try:
        _open_store(uri)
    except Exception as e:  # noqa: BLE001 - any failure here means "cannot track"
        first = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
        raise TrackingError(f"tracking URI {uri}: cannot use the store ({first}). Fix: {fix}") from None


#: How long opening a SQLite store is tried again after a failure that another process's
#: creation of its tables caused (MLflow migrates a new store on first use, and two
#: processes that do it at once collide; on a loaded machine a migration takes seconds), and
#: how long apart the tries are.
STORE_OPEN_TIMEOUT_S = 30.0
STORE_OPEN_WAIT_S = 0.5


def _open_store(uri: str) -> None:
    """Open the store once (MLflow creates or migrates a SQLite store's tables then). A
    SQLite store is opened under an exclusive lock on ``<db>.lock``, so that gustwind
    processes that start at once create its tables one after the other, and tried again
    where a process that takes no lock (an ``mlflow ui``, a script) was creating them."""
    from mlflow.tracking import MlflowClient

    if not uri.startswith("sqlite:///"):
        MlflowClient(uri).search_experiments(max_results=1)
        return
    import fcntl

    with open(uri[len("sqlite:///"):] + ".lock", "a") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        deadline = time.monotonic() + STORE_OPEN_TIMEOUT_S
        while True:
            try:
                MlflowClient(uri).search_experiments(max_results=1)
                return
            except Exception as e:  # noqa: BLE001 - told apart below
                if time.monotonic() > deadline or not _creation_race(e):
                    raise
                time.sleep(STORE_OPEN_WAIT_S)


#: What opening a SQLite store gives where no other process is to blame: the file is not a
#: store, or cannot be written. Anything else while a store is opened under the lock can be
#: another process's creation or migration of its tables, and MLflow's errors then are many
#: (a table or column that already exists or is not there yet, a bare column name from a
#: half-migrated table, an alembic version row that moved, the default experiment created
#: twice, a database locked), so those are tried again until STORE_OPEN_TIMEOUT_S.
_STORE_BROKEN_SIGNS = ("file is not a database", "malformed", "readonly", "read-only",
                       "unable to open database", "disk i/o error", "database or disk is full",
                       "permission denied")


def _creation_race(error: Exception) -> bool:
    """Whether ``error`` can be another process's creation of a store's tables."""
    text = str(error).lower()
    return not any(sign in text for sign in _STORE_BROKEN_SIGNS)


def code_version() -> str:
    """The git sha of the code (+"-dirty" with local changes), GUSTWIND_CODE_VERSION, or unknown."""
    if os.environ.get("GUSTWIND_CODE_VERSION"):
        return os.environ["GUSTWIND_CODE_VERSION"]
    here = os.path.dirname(os.path.abspath(__file__))
    try:
        sha = subprocess.run(["git", "rev-parse", "HEAD"], cwd=here, capture_output=True,
                             text=True, timeout=5, check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=here,
                               capture_output=True, text=True, timeout=5).stdout.strip()
        return sha + ("-dirty" if dirty else "")
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def flatten(data: Any, prefix: str = "") -> dict[str, str]:
    """Nested dicts -> {"a.b": "value"}; lists and scalars as JSON-ish strings."""
    out: dict[str, str] = {}
    if isinstance(data, dict):
        for k, v in data.items():
            out.update(flatten(v, f"{prefix}.{k}" if prefix else str(k)))
        if not data and prefix:
            out[prefix] = "{}"
        return out
    try:
        text = data if isinstance(data, str) else json.dumps(data, default=_qualname)
    except (TypeError, ValueError):
        text = repr(data)
    out[prefix] = text[:_PARAM_MAX_CHARS]
    return out


def _qualname(obj) -> str:
    if isinstance(obj, type):
        return f"{obj.__module__}.{obj.__qualname__}"
    return repr(obj)


def _finite(v) -> Optional[float]:
    try:
        f = float(v)
    except (TypeError, ValueError):
        return None
    return f if math.isfinite(f) else None


class _TrialRun:
    def __init__(self, run_id: str, last_steps: dict[str, int]):
        self.run_id = run_id
        self.last_steps = last_steps  # metric key -> last step already logged


class Tracker:
    """The experiment's MLflow runs (parent + one per trial) as seen from the Tune driver."""

    def __init__(self, uri: str, experiment, grid_dir: str, *, resume: bool = False):
        from mlflow.tracking import MlflowClient

        self.uri = uri
        self.client = MlflowClient(uri)
        self.experiment = experiment
        self.grid_dir = grid_dir if "://" in grid_dir else os.path.abspath(grid_dir)
        self.code_version = code_version()
        name = experiment.experiment_name
        found = self.client.get_experiment_by_name(name)
        if found is not None and found.lifecycle_stage == "deleted":
            self.client.restore_experiment(found.experiment_id)
        self.experiment_id = found.experiment_id if found else self.client.create_experiment(name)
        self.parent_run_id = self._find_or_create_parent(resume)
        self._runs: dict[str, _TrialRun] = {}

    # ---------------------------------------------------------------- runs --
    def _search(self, filter_string: str):
        return self.client.search_runs([self.experiment_id], filter_string=filter_string,
                                       max_results=1000)

    def _find_or_create_parent(self, resume: bool) -> str:
        found = self._search(f"tags.role = 'grid' and tags.grid_dir = '{self.grid_dir}'")
        if found:
            run = found[0]
            if run.info.status != "RUNNING":
                self.client.update_run(run.info.run_id, status="RUNNING")
            return run.info.run_id
        e = self.experiment
        run = self.client.create_run(
            self.experiment_id,
            run_name=f"{e.name} grid {os.path.basename(self.grid_dir)}",
            tags={
                "role": "grid", "grid_dir": self.grid_dir, "code_version": self.code_version,
                "mlflow.source.git.commit": self.code_version.split("-")[0],
                "experiment_file": os.path.abspath(e.path) if e.path else "",
                "mlflow.note.content": e.description or "",
                "trials": str(len(e.trials())),
            },
        )
        params = {"file": os.path.basename(e.path), "trials": len(e.trials()),
                  "methods": [m.label for m in e.methods()], "wind_levels": e.env.wind_levels,
                  "seeds": e.seeds}
        self._log_params(run.info.run_id, flatten(params))
        return run.info.run_id

    def trial_run(self, trial_id: str, spec: TrialSpec, *, reopen: bool = False) -> _TrialRun:
        """The run of trial ``trial_id``: found again (resume) or created with tags and params.

        ``reopen`` marks a found run RUNNING again (a trial that Tune starts again)."""
        if trial_id in self._runs:
            if reopen:
                self.client.update_run(self._runs[trial_id].run_id, status="RUNNING")
            return self._runs[trial_id]
        found = self._search(f"tags.trial_id = '{trial_id}' and tags.grid_dir = '{self.grid_dir}'")
        if found:
            run_id = found[0].info.run_id
            last = {key: max(m.step for m in self.client.get_metric_history(run_id, key))
                    for key in found[0].data.metrics}
            if reopen and found[0].info.status != "RUNNING":
                self.client.update_run(run_id, status="RUNNING")
            tr = _TrialRun(run_id, last)
        else:
            tags = {
                "mlflow.parentRunId": self.parent_run_id,
                "role": "trial", "grid_dir": self.grid_dir, "trial_id": trial_id,
                "trial": spec.trial, "method": spec.method, "algorithm": spec.algorithm,
                "variant": spec.variant or "none", "wind_level": str(spec.wind_level),
                "seed": str(spec.seed), "reward": spec.env.reward,
                "code_version": self.code_version,
                "mlflow.source.git.commit": self.code_version.split("-")[0],
            }
            run = self.client.create_run(self.experiment_id, run_name=spec.run_name, tags=tags)
            params = flatten(spec.to_dict(), "spec")
            try:
                params.update(flatten(_plain(build_rllib_config(spec).to_dict()), "rllib"))
            except Exception as e:  # noqa: BLE001 - params are a record, not a gate
                params["rllib.error"] = str(e)[:_PARAM_MAX_CHARS]
            self._log_params(run.info.run_id, params)
            tr = _TrialRun(run.info.run_id, {})
        self._runs[trial_id] = tr
        return tr

    def _log_params(self, run_id: str, params: dict[str, str]) -> None:
        from mlflow.entities import Param

        items = [Param(k[:250], v) for k, v in sorted(params.items())]
        for i in range(0, len(items), _BATCH_PARAMS):
            self.client.log_batch(run_id, params=items[i:i + _BATCH_PARAMS])

    # ------------------------------------------------------------- metrics --
    def log_result(self, trial_id: str, spec: TrialSpec, result: dict) -> int:
        """Log one Tune result of a trial; returns how many metric values were written."""
        from mlflow.entities import Metric

        tr = self.trial_run(trial_id, spec)
        now = int(time.time() * 1000)
        metrics = []
        step = int(result.get("episodes_total", 0))

        def add(key: str, value, at: int):
            v = _finite(value)
            if v is None or at <= tr.last_steps.get(key, -1):
                return
            metrics.append(Metric(key, v, now, at))

        if spec.tracking.log_per_episode:
            first = int(result.get("first_episode", 1))
            for key, values in (result.get("per_episode") or {}).items():
                for i, v in enumerate(values):
                    add(key, v, first + i)
        for key, value in (result.get("tracked") or {}).items():
            add(key, value, step)
        add(N.TIME_TOTAL_S, result.get("time_total_s"), step)
        add(N.TRAIN_ITERATION, result.get("training_iteration"), step)
        for i in range(0, len(metrics), _BATCH_METRICS):
            self.client.log_batch(tr.run_id, metrics=metrics[i:i + _BATCH_METRICS])
        for m in metrics:
            tr.last_steps[m.key] = max(tr.last_steps.get(m.key, -1), m.step)
        return len(metrics)

    def log_metrics(self, trial_id: str, spec: TrialSpec, values: dict[str, float], step: int) -> None:
        from mlflow.entities import Metric

        tr = self.trial_run(trial_id, spec)
        now = int(time.time() * 1000)
        items = [Metric(k, float(v), now, step) for k, v in values.items() if _finite(v) is not None]
        if items:
            self.client.log_batch(tr.run_id, metrics=items)

    def has_metric(self, trial_id: str, spec: TrialSpec, key: str) -> bool:
        tr = self.trial_run(trial_id, spec)
        return key in self.client.get_run(tr.run_id).data.metrics

    def log_artifacts(self, trial_id: str, spec: TrialSpec, local_path: str, artifact_path: str) -> None:
        tr = self.trial_run(trial_id, spec)
        if os.path.isdir(local_path):
            self.client.log_artifacts(tr.run_id, local_path, artifact_path)
        else:
            self.client.log_artifact(tr.run_id, local_path, artifact_path)

    def log_resolved_experiment(self) -> None:
        """The experiment as it runs (defaults filled in, --set / --seed / --only applied), as
        ``experiment.yaml`` on the grid run: what was trained, whatever the file says now."""
        import tempfile

        import yaml

        from gustrun.schema.spec import as_file_data

        resolved = as_file_data(self.experiment)
        with tempfile.TemporaryDirectory() as tmp:
            path = os.path.join(tmp, "experiment.yaml")
            with open(path, "w") as fh:
                yaml.safe_dump(resolved, fh, sort_keys=False)
            self.client.log_artifact(self.parent_run_id, path)

    def end_trial(self, trial_id: str, spec: TrialSpec, status: str) -> None:
        tr = self.trial_run(trial_id, spec)
        self.client.set_terminated(tr.run_id, status=status)

    def finish(self, status: str = "FINISHED") -> None:
        self.client.set_terminated(self.parent_run_id, status=status)


def _plain(data):
    """An RLlib config dict with only what reads well as params (no classes' reprs of objects)."""
    if isinstance(data, dict):
        return {str(k): _plain(v) for k, v in data.items()}
    if isinstance(data, (list, tuple)):
        return [_plain(v) for v in data]
    if isinstance(data, type):
        return _qualname(data)
    if data is None or isinstance(data, (bool, int, float, str)):
        return data
    return type(data).__name__


# ------------------------------------------------------------ Tune callback --
#: The driver's tracker. The callback below looks it up here instead of holding it, so that
#: Tune can pickle the callback into its experiment state and a resumed run (which unpickles
#: it) tracks into whatever the resuming CLI call set up.
_ACTIVE: Optional[Tracker] = None


def set_active_tracker(tracker: Optional[Tracker]) -> None:
    global _ACTIVE
    _ACTIVE = tracker


def _spec(trial) -> TrialSpec:
    """A Tune trial's spec, typed again (Tune holds it as plain data)."""
    return TrialSpec.from_dict(trial.config["trial"])


class TrackingCallback(tune.Callback):
    """Tune callback: each trial result -> one MLflow log_batch in the driver."""

    def on_trial_start(self, iteration, trials, trial, **info):
        if _ACTIVE is not None:
            _ACTIVE.trial_run(trial.trial_id, _spec(trial), reopen=True)

    def on_trial_result(self, iteration, trials, trial, result, **info):
        if _ACTIVE is not None:
            _ACTIVE.log_result(trial.trial_id, _spec(trial), result)

    def on_trial_complete(self, iteration, trials, trial, **info):
        if _ACTIVE is not None:
            _ACTIVE.end_trial(trial.trial_id, _spec(trial), "FINISHED")

    def on_trial_error(self, iteration, trials, trial, **info):
        if _ACTIVE is not None:
            _ACTIVE.end_trial(trial.trial_id, _spec(trial), "FAILED")
