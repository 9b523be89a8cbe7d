"""What went wrong with a failed trial, in one line for the console."""
from __future__ import annotations

import os

# Ray's errors when a trial's process or its node goes away (a node lost, a worker killed or
# out of memory): the console names the cause before Ray's own words.
_LOST = ("ActorUnavailableError", "ActorDiedError", "NodeDiedError", "RayActorError",
         "OwnerDiedError", "WorkerCrashedError", "OutOfMemoryError", "The actor died",
         "node has died", "is unavailable")


def error_line(trial) -> str:
    """The last line of a failed trial's error that says what went wrong (the exception):
    from Tune's error file in the driver's copy of the trial (written at the failure), else
    the one in the storage (synced later). A lost process or node says so first."""
    lines = []
    for path in (getattr(trial, "error_file", None), os.path.join(str(trial.path), "error.txt")):
        try:
            with open(path) as fh:
                lines = [ln.strip() for ln in fh if ln.strip()]
            break
        except (OSError, TypeError):
            continue
    if not lines:
        return "see error.txt"
    line = next((ln for ln in reversed(lines)
                 if "Error" in ln.split(":")[0] or "Exception" in ln.split(":")[0]), lines[-1])
    if any(name in line for name in _LOST) or any(name in ln for ln in lines for name in _LOST):
        line = f"its process or node was lost ({line})"
    return line[:400]
