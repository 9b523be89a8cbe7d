"""Known-harmless console notices of Ray, RLlib and Tune, filtered in every process.

``quiet_known_notices()`` runs in the gustwind driver, in each trial (GustTrial.setup) and
in each env runner (``algos.episode_metrics.EpisodeMetricsCallback`` and DDPG's exploration
callback are built before the env runner's module). It lowers a few loggers and drops, by a
piece of their text, the lines listed in ``_KNOWN_NOTICES``, and the traceback of a
SystemExit raised into a finalizer as the process exits; every other warning still shows.
``GUSTWIND_VERBOSE=1`` (``gustwind train --verbose``) keeps everything.
"""
from __future__ import annotations

import logging
import os
import sys

#: Loggers whose INFO/WARNING lines in a trial process are known to be harmless here: a line
#: per checkpoint, RLlib's per-config "new API stack" and RLModule(config=...) deprecation
#: notices, Tune's "Install gputil", a trial's "Restored on ... from checkpoint" on --resume
#: (gustwind says "(resuming)"). Errors from them still show.
_QUIET_LOGGERS = {
    "ray.train._internal.storage": logging.WARNING,
    "ray.tune.utils.util": logging.ERROR,
    "ray.rllib": logging.ERROR,
    "ray.tune.trainable.trainable": logging.WARNING,  # "Restored on <ip> from checkpoint: ..."
}


#: Known-harmless lines, by a piece of their text (Ray's deprecation helper logs under
#: ray._common, not under the emitting library, so levels alone do not reach them).
_KNOWN_NOTICES = (
    "on the new API stack!",
    "RLModule(config=[RLModuleConfig object])",
    "Install gputil",
    "Checkpoint successfully created at",
    "Token authentication is enabled",
    "If your trainable is slow to initialize, consider setting reuse_actors",
)


class _KnownNoticeFilter(logging.Filter):
    def filter(self, record: logging.LogRecord) -> bool:
        try:
            message = record.getMessage()
        except Exception:  # noqa: BLE001  (a malformed record: let it through)
            return True
        return not any(notice in message for notice in _KNOWN_NOTICES)


_FILTER = _KnownNoticeFilter()


def _quiet_exit_in_finalizers(unraisable) -> None:
    """sys.unraisablehook: a SystemExit (or KeyboardInterrupt) raised into a finalizer is this
    process exiting (Ray ends an actor by raising SystemExit in it, which can land inside an
    RLlib ``LearnerGroup.__del__``), not an error: drop its "Exception ignored in" traceback;
    every other unraisable exception prints as Python prints it."""
    if isinstance(unraisable.exc_value, (SystemExit, KeyboardInterrupt)):
        return
    sys.__unraisablehook__(unraisable)


def quiet_known_notices() -> None:
    """Drop the known-harmless notices in this process (GUSTWIND_VERBOSE=1 keeps them);
    every other warning still shows."""
    if os.environ.get("GUSTWIND_VERBOSE"):
        return
    import ray.rllib  # noqa: F401  (importing it sets its loggers' levels: do it first)

    sys.unraisablehook = _quiet_exit_in_finalizers

    for name, level in _QUIET_LOGGERS.items():
        logging.getLogger(name).setLevel(level)
    for name in ("", "ray", "ray.rllib", "ray.tune", "ray.train", "ray._common.deprecation"):
        logger = logging.getLogger(name)
        if _FILTER not in logger.filters:
            logger.addFilter(_FILTER)
        for handler in logger.handlers:
            if _FILTER not in handler.filters:
                handler.addFilter(_FILTER)
