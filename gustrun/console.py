"""What the `gustwind` commands print: their own lines; other tools' notices only with --verbose.

Without ``--verbose`` (``GUSTWIND_VERBOSE`` unset) :func:`quiet_driver`, in the driver before
the tracking store or Ray is touched, silences the lines every run printed that say nothing
to the user: MLflow's "Creating initial MLflow database tables..." and "Updating database
tables", Ray's "Started a local Ray instance." and its token-auth hint, Tune's configuration
box with "View detailed results here" and a TensorBoard hint, and Tune's "Wrote the latest
version of all result files". Warnings and errors of every library still show. The notices
of trial and env-runner processes are ``algos.console``'s (every process runs it).

:func:`duration` and :func:`fmt_value` format times and figures for the commands' lines.
:func:`runnable` turns a command of this installation into one the user's shell runs as
printed (``.venv/bin/mlflow`` where the venv is not active), for the hints the commands print.
"""
from __future__ import annotations

import logging
import math
import os
import shutil
import sys

#: Set (to 1) by ``--verbose``; read here, in the runner and in every trial process.
VERBOSE_ENV = "GUSTWIND_VERBOSE"

#: Driver loggers whose INFO lines are other tools' chatter on every run (their warnings and
#: errors still show).
_QUIET_DRIVER_LOGGERS = {
    "mlflow.store.db.utils": logging.WARNING,  # "Creating initial MLflow database tables..."
    "ray._private.worker": logging.WARNING,  # "Started a local Ray instance."
    "ray._private.authentication": logging.ERROR,  # "Token authentication is enabled ..."
    "ray.tune.tune": logging.WARNING,  # "Wrote the latest version of all result files ..."
    "ray.rllib": logging.ERROR,  # "You are running DDPG on the new API stack!" per config
}


def verbose() -> bool:
    return bool(os.environ.get(VERBOSE_ENV))


def quiet_driver() -> None:
    """Silence the known chatter in this (the driver's) process, unless --verbose."""
    if verbose():
        return
    for name, level in _QUIET_DRIVER_LOGGERS.items():
        logging.getLogger(name).setLevel(level)
    # Tune's default output engine prints its configuration box, "View detailed results
    # here" and the TensorBoard hint at verbose=0 too (its experiment_started is not gated by
    # the verbosity); the legacy engine prints nothing at verbose=0, and gustrun.progress
    # shows the progress instead.
    os.environ.setdefault("RAY_AIR_NEW_OUTPUT", "0")
    # Tiny trials checkpoint every iteration on purpose (resume); Tune's warning about it is noise.
    os.environ.setdefault("TUNE_WARN_EXCESSIVE_EXPERIMENT_CHECKPOINT_SYNC_THRESHOLD_S", "0")


def ray_logging_level() -> int:
    """``ray.init(logging_level=...)``: Ray's driver INFO lines only with --verbose."""
    return logging.INFO if verbose() else logging.WARNING


def runnable(command: str) -> str:
    """How to run ``command`` (a console script of this installation: gustwind, mlflow) from
    the user's shell: its bare name where PATH finds this installation's, else its path
    (relative to the working directory where it lies below it, e.g. ``.venv/bin/mlflow``),
    else ``python -m`` with this interpreter."""
    bin_dir = os.path.dirname(sys.executable)
    script = os.path.join(bin_dir, command)
    found = shutil.which(command)
    if found and os.path.realpath(found) == os.path.realpath(script):
        return command
    if os.path.exists(script):
        relative = os.path.relpath(script)
        return relative if not relative.startswith("..") else script
    return f"{sys.executable} -m {_MODULES.get(command, command)}"


#: The module ``python -m`` runs for a console script whose module has another name.
_MODULES = {"gustwind": "gustrun.cli"}


def duration(seconds: float) -> str:
    """``1h05m`` or ``4m02s``."""
    seconds = max(0, int(round(seconds)))
    h, rest = divmod(seconds, 3600)
    return f"{h}h{rest // 60:02d}m" if h else f"{rest // 60}m{rest % 60:02d}s"


def fmt_value(value) -> str:
    """A number with two decimals, or "-" where there is none."""
    try:
        f = float(value)
    except (TypeError, ValueError):
        return "-"
    return "-" if math.isnan(f) else f"{f:.2f}"
