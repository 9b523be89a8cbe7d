"""Run an experiment's grid with Ray Tune: connect to Ray, track to MLflow, checkpoint,
resume, and test each trial's best checkpoint afterwards.

Order of events in :func:`run_experiment`, so that bad input fails before anything costly:
validate the file (gustrun.schema) -> resolve and probe the tracking URI -> connect to Ray ->
check that one trial's placement group fits the cluster (gustrun.resources) -> Tune ->
evaluate every trial's best checkpoint in the driver -> close the MLflow runs.

Where it runs: ``--local`` (or no RAY_ADDRESS) starts a fresh, isolated single-node Ray
(``address="local"``); with RAY_ADDRESS set (inside ``ray job submit``, or exported) or
``--address`` it attaches to that cluster. Trials are Tune trials of
:class:`gustrun.trainable.GustTrial`; their directories live under
``<storage>/<experiment name>/<timestamp>/`` (storage default ``./runs``; on a multi-node
cluster give shared storage, e.g. ``--storage s3://bucket/gustwind`` or an NFS path).
"""
from __future__ import annotations

import dataclasses
import datetime
import json
import os
import tempfile
import time
from typing import Callable, Optional

from ray import tune

from gustrun import console, progress
from gustrun import metric_names as N
# ProgressCallback stays importable from here: Tune's pickled experiments (--resume) name it so.
from gustrun.grid_dirs import (SMOKE_SUFFIX, RunError, budget_extended, resume_grid_dir,
                               set_resume_concurrency, write_grid_trials)
from gustrun.progress import ProgressCallback
from gustrun.console import fmt_value as _fmt
from gustrun.schema import Experiment, TrialSpec

#: Default directory for Tune's experiment state and checkpoints (relative to the cwd).
DEFAULT_STORAGE = "runs"
#: Suffix of the Tune directory of a run started with --local (where it ran; the same grid).
LOCAL_SUFFIX = "-local"




def _trial_name(trial) -> str:
    return trial.config["trial"]["trial"]


def _trial_dirname(trial) -> str:
    return f"{trial.config['trial']['trial']}_{trial.trial_id}"


def local_cpus(exp: Experiment) -> int:
    """The CPUs of the local Ray a run starts: resources.local_num_cpus, else this machine's."""
    return exp.resources.local_num_cpus or os.cpu_count() or 1


def ray_address(*, local: bool, address: Optional[str]) -> Optional[str]:
    """The cluster a run attaches to: --address, else RAY_ADDRESS unless --local; None: it
    starts a local Ray (:func:`connect_ray`)."""
    return address or (None if local else os.environ.get("RAY_ADDRESS"))


def connect_ray(exp: Experiment, *, local: bool, address: Optional[str]) -> str:
    """Start or attach to Ray; returns a line saying which."""
    import ray

    address = ray_address(local=local, address=address)
    if address:
        ray.init(address=address, log_to_driver=True, logging_level=console.ray_logging_level())
        return f"attached to the Ray cluster at {address}"
    num_cpus = local_cpus(exp)
    # An isolated cluster, never whatever else runs on this machine (address="local").
    ray.init(address="local", num_cpus=num_cpus, include_dashboard=False, log_to_driver=True,
             logging_level=console.ray_logging_level())
    return f"started a local Ray with {num_cpus} CPUs"


def check_resources(exp: Experiment, capacity=None) -> None:
    """Each method's trial must fit the cluster, or Tune would wait forever (gustrun.resources).
    ``capacity``: (totals, nodes) to check against instead of the connected cluster's (the
    local Ray a run is about to start: its CPUs, before it starts)."""
    from gustrun.resources import TrialResources, check_trial_fits, cluster_capacity
    from gustrun.rllib_config import build_rllib_config

    seen = set()
    for trial in exp.trials():
        if trial.method.label in seen:
            continue
        seen.add(trial.method.label)
        needs = TrialResources.from_algorithm_config(build_rllib_config(trial.spec()))
        if capacity is None:
            # Count what an autoscaler can still add (a GPU group at 0 nodes, KubeRay's one pod).
            totals, nodes = cluster_capacity()
        else:
            totals, nodes = capacity
            # Only what is known before the cluster starts (its CPUs) is checked here.
            needs = TrialResources.from_bundles(
                (b.role, {k: v for k, v in b.resources.items() if k in totals}) for b in needs.bundles)
        try:
            check_trial_fits(needs, totals, nodes=nodes)
        except ValueError as e:
            where = trial.method.where
            local = ("" if capacity is None else
                     f" Locally: resources.local_num_cpus sets the local Ray's CPUs (now "
                     f"{totals['CPU']:g}; --set resources.local_num_cpus=N).")
            raise RunError(f"{exp.path}: {where} ({trial.method.label}): {e}{local}") from None


def check_storage_shared(storage_root: str, timeout_s: float = 60.0) -> None:
    """On a cluster of several nodes, every node must see the storage path, or the first
    checkpoint a worker node saves fails (Ray 2.60's storage validation): check it before
    any trial starts, by asking a task on each node for a file the driver just wrote there.

    URIs (s3://, gs://, ...) are Tune's storage layer's business and pass unchecked.
    """
    if "://" in storage_root:
        return
    import socket
    import uuid

    import ray
    from ray.util.scheduling_strategies import NodeAffinitySchedulingStrategy

    nodes = [n for n in ray.nodes() if n.get("Alive")]
    if len(nodes) <= 1:
        return
    os.makedirs(storage_root, exist_ok=True)
    marker = os.path.join(storage_root, f".gustwind-storage-check-{uuid.uuid4().hex}")
    with open(marker, "w") as fh:
        fh.write("gustwind: every node must see this file\n")

    def sees(path):  # defined here so Ray ships it by value
        import os as _os
        import socket as _socket

        return _os.path.exists(path), _socket.gethostname()

    task = ray.remote(num_cpus=0)(sees)
    try:
        refs = {n["NodeManagerAddress"] + " (" + n["NodeID"][:8] + ")": task.options(
            scheduling_strategy=NodeAffinitySchedulingStrategy(node_id=n["NodeID"], soft=False)
        ).remote(marker) for n in nodes}
        blind = [name for name, ref in refs.items() if not ray.get(ref, timeout=timeout_s)[0]]
    finally:
        try:
            os.remove(marker)
        except OSError:
            pass
    if blind:
        raise RunError(
            f"--storage {storage_root}: {len(blind)} of the cluster's {len(nodes)} nodes cannot "
            f"see it ({', '.join(blind)}; it is a path on {socket.gethostname()} only), so their "
            "trials could not save checkpoints: give --storage a path every node mounts (NFS, a "
            "ReadWriteMany volume) or a bucket URI, e.g. --storage s3://bucket/gustwind")


def run_experiment(
    exp: Experiment,
    *,
    local: bool = False,
    smoke: bool = False,
    tracking_uri: Optional[str] = None,
    resume: bool = False,
    storage: Optional[str] = None,
    address: Optional[str] = None,
    echo: Callable[[str], None] = print,
    resume_command: Optional[str] = None,
) -> int:
    """Train every trial of ``exp``; returns the process exit code (0: all trials finished).

    ``local``: start a fresh local Ray even where RAY_ADDRESS is set. ``smoke``: ``exp`` was
    loaded with its ``smoke:`` block, a grid of its own (its directory ends in -smoke, and
    --resume continues only smoke runs then, only full runs otherwise)."""
    from gustrun import tracking

    console.quiet_driver()  # other tools' chatter only with --verbose, from the first line on
    if ray_address(local=local, address=address) is None:
        # A trial the local Ray cannot hold is a one-line error before anything starts.
        check_resources(exp, capacity=({"CPU": float(local_cpus(exp))}, None))
    uri = tracking.resolve_tracking_uri(tracking_uri)
    tracking.check_reachable(uri)  # before Ray: an unreachable store is a one-line error

    storage_root = storage or DEFAULT_STORAGE
    if "://" not in storage_root:
        storage_root = os.path.abspath(storage_root)
    experiment_root = os.path.join(storage_root, exp.name)
    if resume:
        grid_dir = resume_grid_dir(experiment_root, exp.name, [t.name for t in exp.trials()],
                                   smoke=smoke)
    else:
        stamp = datetime.datetime.now().strftime("%Y%m%d-%H%M%S") + (
            SMOKE_SUFFIX if smoke else LOCAL_SUFFIX if local else "")
        grid_dir = os.path.join(experiment_root, stamp)

    trials = exp.trials()
    echo(f"gustwind: {exp.name}: {len(trials)} trials "
         f"({len(exp.methods())} methods x {len(exp.env.wind_levels)} wind levels x "
         f"{len(exp.seeds)} seeds); tracking to {uri}")
    echo(f"gustwind: trial state and checkpoints in {grid_dir}" + (" (resuming)" if resume else ""))

    from gustrun.trainable import quiet_known_notices

    quiet_known_notices()  # the same harmless notices in this driver process
    import ray

    from gustrun.trainable import CHECKPOINT_SCORE, GustTrial

    where = connect_ray(exp, local=local, address=address)
    # ray.init reconfigures Ray's loggers: quiet the known notices again, after it.
    quiet_known_notices()
    echo("gustwind: " + where)
    check_storage_shared(storage_root)
    if where.startswith("attached") and uri.startswith(("sqlite:", "file:")):
        echo(f"gustwind: warning: tracking to {uri} on the driver's disk; inside a `ray job "
             f"submit` job that directory goes away with the job: pass --tracking-uri http://...")
    try:
        check_resources(exp)
        tracker = tracking.Tracker(uri, exp, grid_dir, resume=resume)
        tracker.log_resolved_experiment()
        tracking.set_active_tracker(tracker)
        param_space = {"trial": tune.grid_search([t.spec().to_dict() for t in trials])}
        from gustrun.trainable import publish_budget

        publish_budget(exp.name, dataclasses.asdict(exp.budget))
        extended = ""
        if resume:
            extended = budget_extended(grid_dir, exp)
            if extended:
                echo(f"gustwind: the budget grew ({extended}): finished trials continue from "
                     "their last checkpoint")
            finished = (tune.ResumeConfig.ResumeType.RESUME if extended
                        else tune.ResumeConfig.ResumeType.SKIP)
            concurrency = exp.resources.max_concurrent_trials or 0  # 0: Tune's "no limit"
            was = set_resume_concurrency(grid_dir, concurrency)
            if was is not None:
                echo(f"gustwind: resources.max_concurrent_trials {was or 'unlimited'} -> "
                     f"{concurrency or 'unlimited'} for the resumed trials")
            tuner = tune.Tuner.restore(
                grid_dir, GustTrial, param_space=param_space,
                _resume_config=tune.ResumeConfig(
                    finished=finished, unfinished=tune.ResumeConfig.ResumeType.RESUME,
                    errored=tune.ResumeConfig.ResumeType.RESUME))
        else:
            ck = exp.checkpoint
            tuner = tune.Tuner(
                GustTrial,
                param_space=param_space,
                tune_config=tune.TuneConfig(
                    max_concurrent_trials=exp.resources.max_concurrent_trials,
                    trial_name_creator=_trial_name,
                    trial_dirname_creator=_trial_dirname,
                    reuse_actors=False,
                ),
                run_config=tune.RunConfig(
                    name=os.path.basename(grid_dir),
                    storage_path=experiment_root,
                    callbacks=[tracking.TrackingCallback(), ProgressCallback()],
                    checkpoint_config=tune.CheckpointConfig(
                        # The best by CHECKPOINT_SCORE is kept; Tune always keeps the latest too.
                        num_to_keep=1,
                        checkpoint_score_attribute=CHECKPOINT_SCORE,
                        checkpoint_score_order="max",
                        checkpoint_frequency=ck.every_iterations,
                        checkpoint_at_end=True,
                    ),
                    failure_config=tune.FailureConfig(max_failures=ck.max_failures),
                    verbose=0,  # ProgressCallback prints one line per result instead
                ),
            )
        if not resume:
            write_grid_trials(grid_dir, [t.name for t in trials])
        progress.set_active(progress.GridProgress(
            [(t.name, t.method.label) for t in trials], dataclasses.asdict(exp.budget)))
        started = time.time()
        try:
            results = tuner.fit()
        finally:
            progress.set_active(None)  # its last line, before anything else prints
        echo(f"gustwind: training took {time.time() - started:.1f} s")
        failed, unfinished = _after_training(
            exp, results, tracker, echo, retrained=bool(resume and extended),
            resume_command=resume_command or f"{console.runnable('gustwind')} train {exp.path} --resume")
        tracker.finish("FAILED" if failed else "KILLED" if unfinished else "FINISHED")
        experiment_id = tracker.experiment_id
    finally:
        tracking.set_active_tracker(None)
        ray.shutdown()
    if uri.startswith("sqlite:///"):
        echo(f"gustwind: see the runs with: {console.runnable('mlflow')} ui --backend-store-uri {uri}  "
             f"(experiment {exp.experiment_name}, #/experiments/{experiment_id}/runs)")
    return 1 if (failed or unfinished) else 0


def _after_training(exp: Experiment, results, tracker, echo,
                    retrained: bool = False, resume_command: str = "") -> tuple[int, int]:
    """Evaluate each finished trial's best checkpoint and log it, then print the table of
    trials; returns (failed, unfinished) trial counts. ``retrained``: the budget grew on this
    --resume, so trials evaluated before are evaluated again (at their new episode count)."""
    from gustrun.trainable import SCORE

    failed = unfinished = 0
    rows = []
    for result in results:
        trial_id = result.metrics.get("trial_id") if result.metrics else None
        name = ((result.config or {}).get("trial") or {}).get("trial") or "_".join(
            os.path.basename(str(result.path)).split("_")[:-2])
        if result.error is None and trial_id is None:
            # Never reported: still queued (or starting) when training stopped (Ctrl-C).
            unfinished += 1
            rows.append((name, "queued", "", "", "after --resume"))
            continue
        if result.error is not None or not result.config:
            failed += 1
            error_file = os.path.join(str(result.path), "error.txt")
            rows.append((name, "FAILED", "", "", error_file if os.path.isfile(error_file)
                         else str(result.error or "no result")[:200]))
            continue
        spec = TrialSpec.from_dict(result.config["trial"])
        if not result.metrics.get("done", False):  # stopped early (Ctrl-C): --resume finishes it
            unfinished += 1
            rows.append((spec.trial, "paused", str(result.metrics.get("episodes_total", "")),
                         _fmt(result.metrics.get(SCORE)), "after --resume"))
            continue
        summary = _evaluate_trial(exp, result, trial_id, spec, tracker, echo, retrained)
        rows.append((spec.trial, "ok", str(result.metrics.get("episodes_total", "")),
                     _fmt(result.metrics.get(SCORE)),
                     f"{summary.distance_mean_m:.2f} m, {summary.survival_rate:.0%} survived, "
                     f"{summary.walking_rate:.0%} walked" if summary else "-"))
    # Trials Tune had not created yet when training stopped (it adds them as slots free up).
    for trial in exp.trials():
        if trial.name not in {r[0] for r in rows}:
            unfinished += 1
            rows.append((trial.name, "queued", "", "", "after --resume"))
    width = max(len(r[0]) for r in rows) if rows else 10
    echo(f"{'trial':<{width}}  status  episodes  return(100)  evaluation")
    for name, status, eps, ret, ev in rows:
        echo(f"{name:<{width}}  {status:<6}  {eps:>8}  {ret:>11}  {ev}")
    if unfinished:
        echo(f"gustwind: {unfinished} trial(s) did not finish; continue with: {resume_command}")
    done = [str(r.path) for r in results if r.error is None and r.path and r.metrics
            and r.metrics.get("done", False) and os.path.isdir(str(r.path))]
    if done:
        # A trial's directory means its kept checkpoint (gustrun.evaluate.find_checkpoint).
        echo(f"gustwind: test a kept policy at other winds or on video, e.g.: "
             f"{console.runnable('gustwind')} evaluate {done[0]} --wind-level 0 3 6 "
             f"--episodes 10 --video walk.mp4" +
             (f"  (each of the {len(done)} trials is a directory of {os.path.dirname(done[0])})"
              if len(done) > 1 else ""))
    return failed, unfinished


def _evaluate_trial(exp: Experiment, result, trial_id: str, spec: TrialSpec, tracker, echo,
                    retrained: bool):
    """Test one finished trial's best checkpoint (its last if the best cannot be read) at its
    own wind level and at ``evaluation.wind_levels``, log the metrics, the video and the
    checkpoint to its MLflow run, and its learning curve; the summary at its own level, or
    None (nothing tested: evaluated before, or no episodes asked for)."""
    from gustrun.evaluate import evaluate_checkpoint
    from gustrun.trainable import CHECKPOINT_SCORE, SCORE

    # A grid started before CHECKPOINT_SCORE existed kept its checkpoints by SCORE (equal
    # without a curriculum): rank by the score all of its kept checkpoints carry.
    kept = [metrics for _, metrics in (getattr(result, "best_checkpoints", None) or [])]
    metric = CHECKPOINT_SCORE if kept and all(CHECKPOINT_SCORE in m for m in kept) else SCORE
    try:
        best = result.get_best_checkpoint(metric, "max")
    except Exception:  # noqa: BLE001 - no scored checkpoint: fall back to the last one
        best = None
    candidates = [c for c in (best, result.checkpoint) if c is not None]
    ev = exp.evaluation
    own_level = spec.wind_level
    other_levels = [lv for lv in (ev.wind_levels or []) if lv != own_level]
    # Evaluated already (an earlier run of this grid) unless levels were added since.
    done = not retrained and tracker.has_metric(trial_id, spec, N.EVAL_DISTANCE_M_MEAN) and all(
        tracker.has_metric(trial_id, spec, N.eval_level_prefix(lv) + "distance_m_mean")
        for lv in (ev.wind_levels or []))
    summary = None
    for checkpoint in candidates if (ev.episodes > 0 and not done) else []:
        try:
            with tempfile.TemporaryDirectory() as tmp:
                video = os.path.join(tmp, f"{spec.trial}.mp4") if ev.video else None
                summary = evaluate_checkpoint(checkpoint.path, wind_level=own_level,
                                              episodes=ev.episodes, seed=ev.seed, video=video)
                metrics = summary.metrics()
                if ev.wind_levels and own_level in ev.wind_levels:
                    metrics.update(summary.metrics(N.eval_level_prefix(own_level)))
                for level in other_levels:
                    at = evaluate_checkpoint(checkpoint.path, wind_level=level,
                                             episodes=ev.episodes, seed=ev.seed)
                    metrics.update(at.metrics(N.eval_level_prefix(level)))
                tracker.log_metrics(trial_id, spec, metrics,
                                    int(result.metrics.get("episodes_total", 0)))
                if video and os.path.exists(video):
                    tracker.log_artifacts(trial_id, spec, video, "evaluation")
            tracker.log_artifacts(trial_id, spec, checkpoint.path,
                                  "checkpoints/best" if checkpoint is best else "checkpoints/last")
            break
        except Exception as e:  # noqa: BLE001 - a broken checkpoint must not lose the others
            echo(f"gustwind: {spec.trial}: cannot evaluate {checkpoint.path}: {e}")
    if not done:
        if ev.episodes > 0:
            _evaluate_test_chosen(result, trial_id, spec, ev, tracker, echo)
        _log_curve(tracker, trial_id, spec)
    return summary


def _evaluate_test_chosen(result, trial_id: str, spec: TrialSpec, ev, tracker, echo) -> None:
    """Under checkpoint.select: return, the best checkpoint by test too (the latest
    checkpoint's TEST_CHOSEN_SUBDIR): tested as the kept one is, on the same seeds, logged
    under ``eval_test_chosen/`` with the env steps and episodes it was taken at (``train_*``),
    and its checkpoint as ``checkpoints/test_chosen``."""
    from gustrun.evaluate import evaluate_checkpoint
    from gustrun.schema import STATE_FILE, TEST_CHOSEN_SUBDIR

    latest = getattr(result, "checkpoint", None)
    path = os.path.join(latest.path, TEST_CHOSEN_SUBDIR) if latest is not None else None
    if path is None or not os.path.isfile(os.path.join(path, STATE_FILE)):
        return
    prefix = N.EVAL_TEST_CHOSEN_PREFIX
    try:
        with open(os.path.join(path, STATE_FILE)) as f:
            chosen = json.load(f)
        metrics = {prefix + "train_env_steps": float(chosen["env_steps"]),
                   prefix + "train_episodes": float(chosen["episodes"])}
        own = spec.wind_level
        for level in [own] + [lv for lv in (ev.wind_levels or []) if lv != own]:
            at = evaluate_checkpoint(path, wind_level=level, episodes=ev.episodes, seed=ev.seed)
            if level == own:
                metrics.update(at.metrics(prefix))
            if level in (ev.wind_levels or []):
                metrics.update(at.metrics(f"{prefix}level{int(level)}/"))
        tracker.log_metrics(trial_id, spec, metrics, int(result.metrics.get("episodes_total", 0)))
        tracker.log_artifacts(trial_id, spec, path, "checkpoints/test_chosen")
    except Exception as e:  # noqa: BLE001 - the kept checkpoint's results stand
        echo(f"gustwind: {spec.trial}: cannot evaluate the test-chosen checkpoint {path}: {e}")


def _log_curve(tracker, trial_id: str, spec: TrialSpec) -> None:
    """The trial's learning curve (from its own tracked metrics) as a PNG artifact."""
    from gustrun.report import plot_run_curve

    tr = tracker.trial_run(trial_id, spec)
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "learning_curve.png")
        if plot_run_curve(tracker.client, tr.run_id, path, title=spec.trial):
            tracker.log_artifacts(trial_id, spec, path, "plots")
