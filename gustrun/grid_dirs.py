"""Where a run's state lives: the grid directories under ``<storage>/<experiment>/``, which
trials each holds, the one ``--resume`` continues, and what a resume may change (the
concurrency, the budget). Paths are local or any URI Tune's storage accepts (s3://, ...).
"""
from __future__ import annotations

import dataclasses
import os
from typing import Iterable, Optional

from ray import tune

from gustrun.schema import Experiment

#: Suffix of the Tune directory of a --smoke run: its grid is the file's `smoke:` one, so
#: --resume keeps smoke and full runs of one file apart.
SMOKE_SUFFIX = "-smoke"


class RunError(RuntimeError):
    """A run cannot start or continue; the message says why and what to do."""



def _fs_and_root(path: str):
    import pyarrow.fs

    if "://" in path:
        return pyarrow.fs.FileSystem.from_uri(path)
    return pyarrow.fs.LocalFileSystem(), path


def _newest_file(grid_dir: str, prefix: str, suffix: str = ""):
    """(filesystem, path) of the grid directory's newest ``prefix*suffix`` file (Tune's
    state files carry a sortable time stamp), or None."""
    import pyarrow.fs

    fs, root = _fs_and_root(grid_dir)
    try:
        infos = fs.get_file_info(pyarrow.fs.FileSelector(root, allow_not_found=True))
    except OSError:
        return None
    paths = sorted(i.path for i in infos if i.type == pyarrow.fs.FileType.File
                   and os.path.basename(i.path).startswith(prefix) and i.path.endswith(suffix))
    return (fs, paths[-1]) if paths else None


#: The trial names a grid was started with, written by gustwind into the grid's directory.
GRID_TRIALS_FILE = "gustwind_trials.json"


def write_grid_trials(grid_dir: str, names: Iterable[str]) -> None:
    """Record which trials a new grid holds (what --resume matches its selection against)."""
    import json

    fs, root = _fs_and_root(grid_dir)
    fs.create_dir(root, recursive=True)
    with fs.open_output_stream(os.path.join(root, GRID_TRIALS_FILE)) as fh:
        fh.write(json.dumps({"trials": sorted(names)}).encode())


def grid_trial_names(grid_dir: str) -> tuple[Optional[frozenset], bool]:
    """The trial names a Tune experiment directory holds, and whether that is the whole grid.

    From gustwind's record of the grid (whole), else from Tune's newest experiment state file,
    which holds only the trials created so far (Tune creates them lazily under
    max_concurrent_trials); (None, False) where neither can be read."""
    import json

    fs, root = _fs_and_root(grid_dir)
    try:
        with fs.open_input_stream(os.path.join(root, GRID_TRIALS_FILE)) as fh:
            return frozenset(json.loads(fh.read().decode())["trials"]), True
    except (OSError, ValueError, KeyError, TypeError):
        pass
    newest = _newest_file(grid_dir, "experiment_state-", ".json")
    if newest is None:
        return None, False
    fs, state = newest
    try:
        with fs.open_input_stream(state) as fh:
            data = json.loads(fh.read().decode())
        names = frozenset(json.loads(t[0])["config"]["trial"]["trial"] for t in data["trial_data"])
        return names, False
    except (OSError, ValueError, KeyError, TypeError, IndexError):
        return None, False


def latest_grid_dir(experiment_root: str, *, smoke: Optional[bool] = None,
                    trials: Optional[Iterable[str]] = None) -> Optional[str]:
    """The newest Tune experiment directory under ``<storage>/<name>``, or None.

    ``trials``: only a directory that holds exactly these trial names (a grid run method by
    method with --only keeps one directory per selection; where only Tune's state says which,
    the trials it has created so far must be among them); one whose names cannot be read
    still counts. Works for local paths and for URIs Tune's storage accepts (s3://, gs://, ...)."""
    import pyarrow.fs

    fs, root = _fs_and_root(experiment_root)
    try:
        infos = fs.get_file_info(pyarrow.fs.FileSelector(root, allow_not_found=True))
    except OSError:
        return None
    candidates = sorted((os.path.basename(i.path) for i in infos
                         if i.type == pyarrow.fs.FileType.Directory), reverse=True)
    if smoke is not None:  # a --smoke run and a full run of one file are different grids
        candidates = [d for d in candidates if d.endswith(SMOKE_SUFFIX) == smoke]
    wanted = frozenset(trials) if trials is not None else None
    for d in candidates:
        path = os.path.join(experiment_root, d)
        if not tune.Tuner.can_restore(path):
            continue
        if wanted is not None:
            held, whole = grid_trial_names(path)
            if held is not None and not (held == wanted if whole else held <= wanted):
                continue
        return path
    return None


def _names(names, most: int = 4) -> str:
    names = sorted(names)
    return ", ".join(names[:most]) + (f" and {len(names) - most} more" if len(names) > most else "")


def resume_grid_dir(experiment_root: str, exp_name: str, trials: list[str], *,
                    smoke: bool) -> str:
    """The grid directory --resume continues: the newest that holds exactly ``trials``, or a
    one-line RunError that says which trials the newest run holds and what to do."""
    kind = "--smoke " if smoke else ""
    grid_dir = latest_grid_dir(experiment_root, smoke=smoke, trials=trials)
    if grid_dir is not None:
        return grid_dir
    newest = latest_grid_dir(experiment_root, smoke=smoke)
    if newest is None:
        raise RunError(f"--resume: no {kind}run of {exp_name} to resume under {experiment_root}; "
                       "run without --resume to start one")
    held = grid_trial_names(newest)[0] or frozenset()
    raise RunError(
        f"--resume: no {kind}run of {exp_name} under {experiment_root} holds the "
        f"{len(trials)} selected trials ({_names(trials)}); the newest, "
        f"{os.path.basename(newest)}, holds {_names(held)}: resume with the --only/--seed "
        "filters it was started with, or run without --resume to start the selected trials")


def set_resume_concurrency(grid_dir: str, max_concurrent: int) -> Optional[int]:
    """Make a resumed grid run ``max_concurrent`` trials at a time; returns the number it was
    started with where that differs (None: unchanged or not known).

    Tune restores its trial generator's concurrency from the grid's search state
    (``basic-variant-state-*.json``, a cloudpickled dict) over the one a resume asks for, so a
    grid started one trial at a time would stay so on a bigger machine: the newest state file
    is rewritten (atomically) with the new limit."""
    import ray.cloudpickle as cloudpickle

    newest = _newest_file(grid_dir, "basic-variant-state-")
    if newest is None:
        return None
    fs, path = newest
    try:
        with fs.open_input_stream(path) as fh:
            state = cloudpickle.loads(fh.read())
    except Exception:  # noqa: BLE001 - an unreadable state: Tune's own resume decides
        return None
    old = state.get("max_concurrent") if isinstance(state, dict) else None
    if old is None or old == max_concurrent:
        return None
    state["max_concurrent"] = max_concurrent
    tmp = os.path.join(os.path.dirname(path), ".gustwind-" + os.path.basename(path))
    with fs.open_output_stream(tmp) as fh:
        fh.write(cloudpickle.dumps(state))
    fs.move(tmp, path)
    return int(old)


def budget_extended(grid_dir: str, exp: Experiment) -> str:
    """How the file's budget exceeds the budget the grid's trials were started with (from
    their params.json), e.g. "env_steps 150000 -> 400000"; "" if it does not."""
    import glob
    import json

    new = dataclasses.asdict(exp.budget)
    for params in glob.glob(os.path.join(grid_dir, "*", "params.json")):
        try:
            with open(params) as fh:
                old = json.load(fh)["trial"]["budget"]
        except (OSError, ValueError, KeyError, TypeError):
            continue
        for key in ("env_steps", "episodes"):
            if new.get(key) and old.get(key) and new[key] > old[key]:
                return f"{key} {old[key]} -> {new[key]}"
    return ""
