"""What `gustwind train` shows while it trains: each running trial against its budget, and the
whole grid (trials done, running and queued, and the time left), from the measured rates.

On a terminal the display is a block of lines at the bottom, redrawn in place (at most every
:data:`LIVE_REFRESH_S`): one line per running trial with a bar, its share of the budget (never
over 100 %; an iteration may end a few episodes past the budget, the summary table gives the
real count), return(100), env steps/s and its ETA, and one line for the grid with its ETA.
Events (a trial started, finished, failed, restarted) print above the block and stay; so does
whatever else writes to stdout or stderr meanwhile (Ray's worker lines).

Anywhere else (a CI log, ``ray job logs``, a pipe) it degrades to plain lines: a trial's first
result, then at most one line per trial every :data:`PLAIN_TRIAL_INTERVAL_S` and its last, the
events, and a grid line after every trial that ends and every :data:`PLAIN_GRID_INTERVAL_S`.
``GUSTWIND_PROGRESS=plain`` (or ``live``) overrides the choice.

Rates are measured in this session (a resumed trial's rate starts afresh): a trial's from its
first result on (that iteration's own time counts, so the first line has an ETA, for a budget
in episodes once one has ended). The grid ETA
schedules what is left onto the running slots: each running trial's remaining budget at its
own rate, then each queued trial's whole budget at its method's mean rate (or the mean of all
measured trials, for a method not seen yet). It counts training only, not the evaluation
after it.

The runner makes one :class:`GridProgress` per ``gustwind train`` and makes it the active one
(:func:`set_active`); Tune calls :class:`ProgressCallback`, which keeps no state of its own, so
the copy Tune pickles into the experiment and restores on ``--resume`` works unchanged.
"""
from __future__ import annotations

import math
import os
import shutil
import sys
import threading
import time
from dataclasses import dataclass
from typing import Callable, Iterable, Optional, TextIO

from ray import tune

from gustrun import metric_names as N
from gustrun.console import duration, fmt_value, runnable
from gustrun.trial_errors import error_line
from gustrun.schema.spec import curriculum_level, curriculum_settings

#: Least time between two redraws of the live block (a terminal).
LIVE_REFRESH_S = 0.5
#: Plain lines: least time between two result lines of one trial (its first and last always show).
PLAIN_TRIAL_INTERVAL_S = 30.0
#: Plain lines: least time between two grid lines, besides the one after each trial that ends.
PLAIN_GRID_INTERVAL_S = 300.0
#: Characters of a progress bar.
BAR_WIDTH = 20
#: Most running trials the live block lists one line each; the rest are counted.
LIVE_MAX_TRIAL_LINES = 12
#: Environment variable that forces the mode: "plain" or "live".
MODE_ENV = "GUSTWIND_PROGRESS"

QUEUED, RUNNING, DONE, FAILED = "queued", "running", "done", "failed"
#: Tune's trial statuses, as the grid counts them.
_TUNE_STATUS = {"PENDING": QUEUED, "PAUSED": QUEUED, "RUNNING": RUNNING,
                "TERMINATED": DONE, "ERROR": FAILED}


@dataclass
class TrialProgress:
    """One trial's progress against its budget in this session."""

    name: str
    method: str
    status: str = QUEUED
    unit: str = "episodes"  # or "env steps"
    total: int = 0
    done: int = 0
    iteration: int = 0
    return_100: float = float("nan")
    env_steps: int = 0
    # Where this session's measurement starts: the start of the trial's first result's iteration.
    base_time: Optional[float] = None
    base_units: int = 0
    base_env_steps: int = 0
    last_time: Optional[float] = None
    training_s: float = 0.0
    last_plain_line: float = -math.inf

    @property
    def fraction(self) -> float:
        """Share of the budget done, at most 1."""
        if self.status == DONE:
            return 1.0
        return min(self.done, self.total) / self.total if self.total > 0 else 0.0

    def units_per_s(self) -> Optional[float]:
        if self.base_time is None or self.last_time is None:
            return None
        elapsed = self.last_time - self.base_time
        return (self.done - self.base_units) / elapsed if elapsed > 0 else None

    def env_steps_per_s(self) -> Optional[float]:
        if self.base_time is None or self.last_time is None:
            return None
        elapsed = self.last_time - self.base_time
        return (self.env_steps - self.base_env_steps) / elapsed if elapsed > 0 else None

    def seconds_left(self, now: float) -> Optional[float]:
        """Time to the budget at the measured rate, counted from the last result."""
        rate = self.units_per_s()
        if not rate or rate <= 0:
            return None
        left = max(0, self.total - self.done) / rate
        return max(0.0, left - (now - self.last_time))


class GridProgress:
    """The progress of one grid of trials, shown on ``stream`` (default: stdout)."""

    def __init__(self, trials: Iterable[tuple[str, str]], budget: Optional[dict] = None, *,
                 stream: Optional[TextIO] = None, live: Optional[bool] = None,
                 clock: Callable[[], float] = time.monotonic):
        """``trials``: (name, method) of every trial of the grid; ``budget``: the grid's
        (``episodes`` or ``env_steps``), the total of each trial until its results say."""
        self.trials = {name: TrialProgress(name, method) for name, method in trials}
        for trial in self.trials.values():
            _set_budget(trial, budget or {})
        self._stream = stream if stream is not None else sys.stdout
        self.live = _live_mode(self._stream) if live is None else live
        self._clock = clock
        self._started = clock()
        self._lock = threading.RLock()
        self._drawn = 0  # lines of the live block now on the screen
        self._last_draw = -math.inf
        self._last_grid_line = clock()
        self._partial = ""  # text written above the block that has no newline yet
        self._saved_streams = None
        self._closed = False
        if self.live:
            self._capture_streams()

    # ------------------------------------------------------------------ events --
    def started(self, name: str) -> None:
        with self._lock:
            trial = self._trial(name)
            trial.status = RUNNING
            self._event(f"[{name}] started")

    def result(self, name: str, result: dict, budget: dict) -> None:
        """A training iteration's result (gustrun.trainable.GustTrial.step's keys)."""
        with self._lock:
            now = self._clock()
            trial = self._trial(name)
            trial.status = RUNNING
            _set_budget(trial, budget)
            if trial.unit == "episodes":
                done = int(result.get("episodes_total", 0))
                before = int(result.get("first_episode", done + 1)) - 1
            else:
                done = int(result.get("env_steps_total", 0))
                before = done - int(result.get("env_steps_this_iter", 0))
            steps = int(result.get("env_steps_total", 0))
            if trial.base_time is None:  # this session's first result: its iteration counts
                trial.base_time = now - float(result.get("time_this_iter_s", 0.0) or 0.0)
                trial.base_units = before
                trial.base_env_steps = steps - int(result.get("env_steps_this_iter", 0))
            trial.done, trial.env_steps, trial.last_time = done, steps, now
            trial.iteration = int(result.get("training_iteration", 0))
            trial.return_100 = float(result.get("episode_return_mean_100", float("nan")))
            trial.training_s = float(result.get("time_total_s", trial.training_s) or 0.0)
            if self.live:
                self._draw(now)
            elif (trial.last_plain_line == -math.inf or result.get("done")
                  or now - trial.last_plain_line >= PLAIN_TRIAL_INTERVAL_S):
                trial.last_plain_line = now
                self._write_line(self.plain_trial_line(trial, now))

    def wind(self, name: str, level, from_env_step: int) -> None:
        """The trial's training wind changed (env.wind_curriculum): an int level, or the
        levels its episodes draw from."""
        what = (f"levels {', '.join(map(str, level))} drawn per episode"
                if isinstance(level, list) else f"level {level}")
        with self._lock:
            self._event(f"[{name}] training wind now {what} (from env step {from_env_step})")

    def wind_force(self, name: str, scales: dict, from_env_step: int) -> None:
        """The trial's adapted levels' training force scales changed (env.wind_force_adaptive)."""
        what = ", ".join(f"level {lv} x{scale:.2f}" for lv, scale in sorted(scales.items()))
        with self._lock:
            self._event(f"[{name}] training wind force now {what} (from env step {from_env_step})")

    def wind_settings(self, name: str, settings: dict, from_env_step: int) -> None:
        """The trial's training wind settings changed (env.settings_curriculum)."""
        what = ", ".join(f"{k}={v}" for k, v in settings.items())
        with self._lock:
            self._event(f"[{name}] training wind settings now {what} (from env step {from_env_step})")

    def finished(self, name: str) -> None:
        with self._lock:
            trial = self._trial(name)
            trial.status = DONE
            over = (f" (budget {trial.total:,})" if trial.done > trial.total > 0 else "")
            trained = f" in {duration(trial.training_s)} of training" if trial.training_s else ""
            self._event(f"[{name}] finished: {trial.done:,} {trial.unit}{over}{trained}")
            self._grid_event()

    def failed(self, name: str, lines: Iterable[str]) -> None:
        with self._lock:
            self._trial(name).status = FAILED
            for line in lines:
                self._event(line)
            self._grid_event()

    def restarting(self, name: str, lines: Iterable[str]) -> None:
        """The trial failed and Tune restarts it (FailureConfig): it is queued again."""
        with self._lock:
            trial = self._trial(name)
            trial.status = QUEUED
            trial.base_time = None  # its next session's rate is measured afresh
            for line in lines:
                self._event(line)

    def statuses(self, statuses: dict[str, str]) -> None:
        """Tune's status of each trial it has created (name -> PENDING, RUNNING, ...)."""
        with self._lock:
            for name, status in statuses.items():
                if name in self.trials and status in _TUNE_STATUS:
                    self.trials[name].status = _TUNE_STATUS[status]

    def tick(self) -> None:
        """Called often (each Tune step): redraw the block, or write a due grid line."""
        with self._lock:
            now = self._clock()
            if self.live:
                if now - self._last_draw >= LIVE_REFRESH_S:
                    self._draw(now)
            elif now - self._last_grid_line >= PLAIN_GRID_INTERVAL_S:
                self._last_grid_line = now
                self._write_line(self.grid_line(now))

    def close(self) -> None:
        """End the display: the block gives way to the grid's final line."""
        with self._lock:
            if self._closed:
                return
            self._closed = True
            if self.live:
                self._erase()
                self._restore_streams()
                if self._partial:
                    self._stream.write(self._partial + "\n")
                    self._partial = ""
            self._write_line(self.grid_line(self._clock(), final=True))

    # ---------------------------------------------------------------- the numbers --
    def counts(self) -> dict[str, int]:
        out = {QUEUED: 0, RUNNING: 0, DONE: 0, FAILED: 0}
        for trial in self.trials.values():
            out[trial.status] += 1
        return out

    def grid_seconds_left(self, now: float) -> Optional[float]:
        """Training time left for the whole grid, from the measured rates (None: no rate
        measured yet for something that is left)."""
        measured = [t for t in self.trials.values() if t.units_per_s()]
        slots = []
        for trial in self.trials.values():
            if trial.status == RUNNING:
                left = trial.seconds_left(now)
                if left is None:
                    rate = _method_rate(measured, trial.method)
                    if rate is None:
                        return None
                    left = max(0, trial.total - trial.done) / rate
                slots.append(left)
        queued = [t for t in self.trials.values() if t.status == QUEUED]
        if not queued:
            return max(slots, default=0.0)
        if not slots:  # nothing runs (yet): one slot, Tune starts the next trial
            slots = [0.0]
        for trial in queued:
            rate = _method_rate(measured, trial.method)
            if rate is None:
                return None
            i = min(range(len(slots)), key=slots.__getitem__)
            slots[i] += max(0, trial.total - trial.done) / rate
        return max(slots)

    def grid_fraction(self) -> float:
        """Share of the whole grid's budget done (queued trials at 0, ended ones at 1)."""
        if not self.trials:
            return 1.0
        return sum(1.0 if t.status in (DONE, FAILED) else t.fraction
                   for t in self.trials.values()) / len(self.trials)

    # ---------------------------------------------------------------- the lines --
    def plain_trial_line(self, trial: TrialProgress, now: float) -> str:
        return (f"[{trial.name}] iter {trial.iteration:>4}  {self._budget_text(trial)}  "
                f"{self._rates_text(trial, now)}")

    def live_trial_line(self, trial: TrialProgress, now: float, width: int) -> str:
        if trial.base_time is None:
            return f"{trial.name:<{width}}  starting"
        return (f"{trial.name:<{width}}  {_bar(trial.fraction)}  {self._budget_text(trial)}  "
                f"{self._rates_text(trial, now)}")

    def grid_line(self, now: float, final: bool = False) -> str:
        c = self.counts()
        n = len(self.trials)
        text = f"grid: {c[DONE]}/{n} trials done"
        if final:
            text += (f", {c[FAILED]} failed" if c[FAILED] else "")
            left = n - c[DONE] - c[FAILED]
            text += (f", {left} not finished" if left else "")
            return text + f" ({duration(now - self._started)})"
        text += f", {c[RUNNING]} running, {c[QUEUED]} queued"
        text += (f", {c[FAILED]} failed" if c[FAILED] else "")
        left = self.grid_seconds_left(now)
        eta = duration(left) if left is not None else "after the first results"
        bar = f"{_bar(self.grid_fraction())}  " if self.live else ""
        return f"{bar}{text}  training ETA {eta}  (elapsed {duration(now - self._started)})"

    @staticmethod
    def _budget_text(trial: TrialProgress) -> str:
        shown = min(trial.done, trial.total) if trial.total else trial.done
        return (f"{shown:,}/{trial.total:,} {trial.unit} ({100 * trial.fraction:3.0f}%)  "
                f"return(100) {fmt_value(trial.return_100):>8}")

    @staticmethod
    def _rates_text(trial: TrialProgress, now: float) -> str:
        steps = trial.env_steps_per_s()
        left = 0.0 if trial.done >= trial.total > 0 else trial.seconds_left(now)
        unknown = ("ETA after its first episode" if trial.unit == "episodes"
                   else "ETA after its first result")
        return (f"{steps:.0f} env steps/s  " if steps is not None else "") + (
            f"ETA {duration(left)}" if left is not None else unknown)

    # ---------------------------------------------------------------- the screen --
    def _trial(self, name: str) -> TrialProgress:
        if name not in self.trials:  # not in the grid given (should not happen): show it anyway
            self.trials[name] = TrialProgress(name, name)
        return self.trials[name]

    def _event(self, line: str) -> None:
        if self.live:
            self._erase()
            self._stream.write(line + "\n")
            self._draw(self._clock())
        else:
            self._write_line(line)

    def _grid_event(self) -> None:
        c = self.counts()
        if not self.live and c[RUNNING] + c[QUEUED]:  # the last one's: close() says it
            self._last_grid_line = self._clock()
            self._write_line(self.grid_line(self._last_grid_line))

    def _write_line(self, line: str) -> None:
        self._stream.write(line + "\n")
        self._stream.flush()

    def _block(self, now: float) -> list[str]:
        running = [t for t in self.trials.values() if t.status == RUNNING]
        width = max((len(t.name) for t in running), default=0)
        lines = [self.live_trial_line(t, now, width) for t in running[:LIVE_MAX_TRIAL_LINES]]
        if len(running) > LIVE_MAX_TRIAL_LINES:
            lines.append(f"... and {len(running) - LIVE_MAX_TRIAL_LINES} more running")
        lines.append(self.grid_line(now))
        columns = shutil.get_terminal_size((100, 24)).columns - 1
        return [ln[:columns] for ln in lines]

    def _draw(self, now: float) -> None:
        if self._closed:
            return
        self._erase()
        lines = self._block(now)
        self._stream.write("".join(ln + "\n" for ln in lines))
        self._stream.flush()
        self._drawn, self._last_draw = len(lines), now

    def _erase(self) -> None:
        if self._drawn:
            # Cursor to the start of the block's first line, then clear to the end of screen.
            self._stream.write(f"\x1b[{self._drawn}F\x1b[J")
            self._drawn = 0

    def write_above(self, text: str) -> None:
        """Other output while the block is drawn: printed above it, whole lines at a time."""
        with self._lock:
            text = self._partial + text
            head, sep, self._partial = text.rpartition("\n")
            if not sep:
                return
            self._erase()
            self._stream.write(head + "\n")
            if not self._closed:
                self._draw(self._clock())
            else:
                self._stream.flush()

    def _capture_streams(self) -> None:
        self._saved_streams = (sys.stdout, sys.stderr)
        sys.stdout = _Above(self, sys.stdout)
        sys.stderr = _Above(self, sys.stderr)

    def _restore_streams(self) -> None:
        if self._saved_streams is not None:
            sys.stdout, sys.stderr = self._saved_streams
            self._saved_streams = None


class _Above:
    """A stand-in for stdout or stderr while the live block is drawn: writes go above it."""

    def __init__(self, display: GridProgress, stream: TextIO):
        self._display, self._stream = display, stream

    def write(self, text: str) -> int:
        self._display.write_above(text)
        return len(text)

    def flush(self) -> None:
        self._stream.flush()

    def __getattr__(self, name):  # isatty, fileno, encoding, ...
        return getattr(self._stream, name)


def _bar(fraction: float) -> str:
    filled = int(round(BAR_WIDTH * min(max(fraction, 0.0), 1.0)))
    return "[" + "#" * filled + "-" * (BAR_WIDTH - filled) + "]"


def _method_rate(measured: list[TrialProgress], method: str) -> Optional[float]:
    own = [t.units_per_s() for t in measured if t.method == method]
    rates = own or [t.units_per_s() for t in measured]
    return sum(rates) / len(rates) if rates else None


def _set_budget(trial: TrialProgress, budget: dict) -> None:
    if budget.get("episodes"):
        trial.unit, trial.total = "episodes", int(budget["episodes"])
    elif budget.get("env_steps"):
        trial.unit, trial.total = "env steps", int(budget["env_steps"])


def _live_mode(stream: TextIO) -> bool:
    forced = os.environ.get(MODE_ENV, "").strip().lower()
    if forced in ("plain", "live"):
        return forced == "live"
    isatty = getattr(stream, "isatty", None)
    return bool(isatty and isatty()) and os.environ.get("TERM", "") != "dumb"


# ------------------------------------------------------------------ Tune's side --
_ACTIVE: Optional[GridProgress] = None


def set_active(display: Optional[GridProgress]) -> None:
    """Make ``display`` the one Tune's callbacks report to (None: close the current one)."""
    global _ACTIVE
    if _ACTIVE is not None and _ACTIVE is not display:
        _ACTIVE.close()
    _ACTIVE = display


def _name(trial) -> str:
    return trial.config["trial"]["trial"]


class ProgressCallback(tune.Callback):
    """Tune's events, passed to the active :class:`GridProgress` (none: nothing shown)."""

    def __init__(self):
        super().__init__()
        #: trial name -> the curriculum wind last said (GridProgress.wind)
        self._winds: dict = {}
        #: trial name -> the settings curriculum's wind settings last said
        self._wind_settings: dict = {}
        #: trial name -> the adapted levels' force scales last said
        self._wind_force: dict = {}

    def on_step_end(self, iteration, trials, **info):
        if _ACTIVE is not None:
            _ACTIVE.statuses({_name(t): t.status for t in trials})
            _ACTIVE.tick()

    def on_trial_start(self, iteration, trials, trial, **info):
        if _ACTIVE is not None:
            _ACTIVE.started(_name(trial))

    def on_trial_result(self, iteration, trials, trial, result, **info):
        from gustrun.trainable import read_budget_override

        if _ACTIVE is None:
            return
        spec = trial.config["trial"]
        env = spec.get("env") or {}
        stages = env.get("wind_curriculum")
        # The wind this iteration's episodes trained at (the trial sets it before each
        # iteration from its env steps): said here, once per change, not by the trial.
        before = int(result.get("env_steps_total", 0)) - int(result.get("env_steps_this_iter", 0))
        if stages:
            level = curriculum_level(stages, before)
            if self._winds.get(spec["trial"]) != level:
                self._winds[spec["trial"]] = level
                _ACTIVE.wind(spec["trial"], level, before)
        if env.get("settings_curriculum"):
            settings = curriculum_settings(env["settings_curriculum"], before,
                                           env.get("settings") or {})
            if self._wind_settings.get(spec["trial"]) != settings:
                self._wind_settings[spec["trial"]] = settings
                _ACTIVE.wind_settings(spec["trial"], settings, before)
        prefix = N.TRAIN_WIND_FORCE_SCALE_PREFIX + "level"
        scales = {int(k[len(prefix):]): float(v) for k, v in (result.get("tracked") or {}).items()
                  if k.startswith(prefix)}
        if scales and self._wind_force.get(spec["trial"]) != scales:
            self._wind_force[spec["trial"]] = scales
            _ACTIVE.wind_force(spec["trial"], scales, before)
        # The run's budget (the file's; a --resume may have raised the trials' own).
        _ACTIVE.result(spec["trial"], result,
                       read_budget_override(spec["experiment"]) or spec["budget"])

    def on_trial_complete(self, iteration, trials, trial, **info):
        if _ACTIVE is not None:
            _ACTIVE.finished(_name(trial))

    def on_trial_recover(self, iteration, trials, trial, **info):
        if _ACTIVE is None:
            return
        name = _name(trial)
        checkpoint = getattr(getattr(trial, "checkpoint", None), "path", None)
        where = f"from {checkpoint}" if checkpoint else "from the start (no checkpoint yet)"
        _ACTIVE.restarting(name, [f"[{name}] failed: {error_line(trial)}",
                                  f"[{name}] restarting {where} "
                                  f"(failure {trial.num_failures}; FailureConfig)"])

    def on_trial_error(self, iteration, trials, trial, **info):
        if _ACTIVE is None:
            return
        name = _name(trial)
        lines = [f"[{name}] FAILED: {error_line(trial)}"]
        checkpoint = getattr(getattr(trial, "checkpoint", None), "path", None)
        if checkpoint:
            lines.append(f"[{name}] last good checkpoint: {checkpoint} (continue with "
                         f"`{runnable('gustwind')} train FILE --resume`)")
        lines.append(f"[{name}] details: {trial.path}/error.txt")
        _ACTIVE.failed(name, lines)
