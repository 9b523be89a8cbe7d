"""The progress display (gustrun.progress) on fixed inputs: a fake clock and the results a
trial reports, for a terminal (the live block) and a log (plain lines)."""
import io
import re

import pytest

from gustrun.console import duration
from gustrun.progress import GridProgress

#: The smoke grid: three methods, each trial 8 episodes.
GRID = [("ddpg-D_wind3_seed0", "ddpg-D"), ("sac_wind3_seed0", "sac"), ("a3c_wind3_seed0", "a3c")]
BUDGET = {"episodes": 8, "env_steps": None}
ANSI = re.compile(r"\x1b\[[0-9;]*[A-Za-z]")


class Clock:
    def __init__(self):
        self.now = 1000.0

    def __call__(self):
        return self.now


class Terminal(io.StringIO):
    def isatty(self):
        return True


def _result(episodes, first_episode, env_steps, steps_this_iter, seconds, iteration, done=False):
    return {"episodes_total": episodes, "first_episode": first_episode,
            "env_steps_total": env_steps, "env_steps_this_iter": steps_this_iter,
            "time_this_iter_s": seconds, "training_iteration": iteration,
            "episode_return_mean_100": 1.5, "time_total_s": seconds * iteration, "done": done}


def _display(live, stream=None):
    clock = Clock()
    stream = stream if stream is not None else (Terminal() if live else io.StringIO())
    return GridProgress(GRID, BUDGET, stream=stream, live=live, clock=clock), clock, stream


def test_the_first_result_has_an_eta_and_a_trial_never_shows_over_100_percent():
    display, clock, out = _display(live=False)
    display.started("ddpg-D_wind3_seed0")
    clock.now += 10
    # 2 episodes (1-2) and 100 env steps in a 10 s iteration: 0.2 episodes/s, 6 left -> 30 s
    display.result("ddpg-D_wind3_seed0", _result(2, 1, 100, 100, 10.0, 1), BUDGET)
    first = out.getvalue().splitlines()[-1]
    assert first == ("[ddpg-D_wind3_seed0] iter    1  2/8 episodes ( 25%)  return(100)     1.50  "
                     "10 env steps/s  ETA 0m30s")
    clock.now += 30
    display.result("ddpg-D_wind3_seed0", _result(11, 3, 400, 300, 30.0, 2, done=True), BUDGET)
    last = out.getvalue().splitlines()[-1]
    assert "8/8 episodes (100%)" in last and "11/8" not in last and "ETA 0m00s" in last
    display.finished("ddpg-D_wind3_seed0")
    lines = out.getvalue().splitlines()
    assert lines[-2] == "[ddpg-D_wind3_seed0] finished: 11 episodes (budget 8) in 1m00s of training"
    # The grid counts the trials of the grid, not the ones Tune has created so far.
    assert lines[-1].startswith("grid: 1/3 trials done, 0 running, 2 queued")


def test_the_grid_eta_schedules_the_queued_trials_on_the_measured_rates():
    display, clock, _ = _display(live=False)
    display.statuses({"ddpg-D_wind3_seed0": "RUNNING", "sac_wind3_seed0": "RUNNING"})
    clock.now += 10
    display.result("ddpg-D_wind3_seed0", _result(2, 1, 100, 100, 10.0, 1), BUDGET)  # 0.2 ep/s
    # Before sac's first result, it and a3c are estimated at the one measured rate: ddpg 30 s,
    # sac 8 / 0.2 = 40 s, a3c 40 s more on the slot that frees first (ddpg's, at 30 s).
    assert display.grid_seconds_left(clock.now) == pytest.approx(70.0)
    display.result("sac_wind3_seed0", _result(4, 1, 100, 100, 10.0, 1), BUDGET)  # 0.4 ep/s
    # ddpg: 6 left / 0.2 = 30 s; sac: 4 / 0.4 = 10 s; a3c queued, never measured: the mean
    # rate (0.3 ep/s) over its 8 episodes = 26.7 s on the slot that frees first (sac's, at
    # 10 s) -> 36.7 s; the grid ends when its last slot does.
    assert display.grid_seconds_left(clock.now) == pytest.approx(10 + 8 / 0.3)
    assert display.counts() == {"queued": 1, "running": 2, "done": 0, "failed": 0}
    clock.now += 5  # time passes without a result: the ETA counts down
    assert display.grid_seconds_left(clock.now) == pytest.approx(5 + 8 / 0.3)
    assert "training ETA 0m32s" in display.grid_line(clock.now)


def test_a_queued_trial_takes_its_own_methods_rate():
    grid = [("ddpg-D_wind3_seed0", "ddpg-D"), ("ddpg-D_wind3_seed1", "ddpg-D"),
            ("sac_wind3_seed0", "sac")]
    clock = Clock()
    display = GridProgress(grid, BUDGET, stream=io.StringIO(), live=False, clock=clock)
    display.statuses({"ddpg-D_wind3_seed0": "RUNNING", "sac_wind3_seed0": "RUNNING"})
    clock.now += 10
    display.result("ddpg-D_wind3_seed0", _result(2, 1, 100, 100, 10.0, 1), BUDGET)  # 0.2 ep/s
    display.result("sac_wind3_seed0", _result(4, 1, 100, 100, 10.0, 1), BUDGET)  # 0.4 ep/s
    # seed 1 of ddpg-D at ddpg-D's 0.2 ep/s: 40 s, after sac's 10 s -> 50 s (ddpg's slot: 30 s)
    assert display.grid_seconds_left(clock.now) == pytest.approx(50.0)


def test_a_resumed_trial_measures_its_rate_from_this_session():
    display, clock, out = _display(live=False)
    clock.now += 10
    # Resumed at episode 5 (of 8): this iteration did episodes 5-6 in 10 s.
    display.result("ddpg-D_wind3_seed0", _result(6, 5, 900, 100, 10.0, 7), BUDGET)
    assert "6/8 episodes ( 75%)" in out.getvalue() and "ETA 0m10s" in out.getvalue()


def test_plain_lines_are_thinned_out_for_logs():
    display, clock, out = _display(live=False)
    for i in range(1, 6):  # five results 5 s apart: the first line only, then the last
        clock.now += 5
        display.result("ddpg-D_wind3_seed0", _result(i, i, 50 * i, 50, 5.0, i, done=i == 5),
                       BUDGET)
    lines = [ln for ln in out.getvalue().splitlines() if "] iter" in ln]
    assert [ln.split()[2] for ln in lines] == ["1", "5"]
    assert "\x1b" not in out.getvalue()


def test_the_live_block_redraws_in_place_and_ends_with_the_grid_line():
    display, clock, term = _display(live=True)
    try:
        display.started("ddpg-D_wind3_seed0")
        display.started("sac_wind3_seed0")
        clock.now += 10
        display.result("ddpg-D_wind3_seed0", _result(2, 1, 100, 100, 10.0, 1), BUDGET)
        print("a line of Ray's worker output")  # goes above the block, whole
        clock.now += 1
        display.tick()
        screen = _screen(term.getvalue())
        assert screen[:3] == ["[ddpg-D_wind3_seed0] started", "[sac_wind3_seed0] started",
                              "a line of Ray's worker output"]
        assert screen[3].startswith("ddpg-D_wind3_seed0  [#####---------------]  2/8 episodes ( 25%)")
        assert screen[4] == "sac_wind3_seed0     starting"
        assert screen[5].startswith("[##--")  # 1/12 of the grid and "0/3 trials done, 2 running, 1 queued" in screen[5]
        assert len(screen) == 6  # the block was redrawn over itself, not appended
    finally:
        display.close()
    screen = _screen(term.getvalue())
    assert screen[-1].startswith("grid: 0/3 trials done, 3 not finished (")
    assert "trials done" not in "".join(screen[3:-1])  # the block is gone


def _screen(text: str) -> list[str]:
    """The lines a terminal shows after ``text``: "ESC[nF" moves n lines up, "ESC[J" clears."""
    lines, row = [""], 0
    for token in re.split(r"(\x1b\[\d*[FJ]|\n)", text):
        if token == "\n":
            row += 1
            if row == len(lines):
                lines.append("")
        elif token and token.startswith("\x1b[") and token.endswith("F"):
            row = max(0, row - int(token[2:-1] or 1))
        elif token == "\x1b[J":
            del lines[row + 1:]
            lines[row] = ""
        elif token:
            lines[row] += token
    return [ln for ln in lines if ln] if not lines[-1] else lines


def test_duration():
    assert duration(0) == "0m00s" and duration(61.4) == "1m01s" and duration(3 * 3600 + 65) == "3h01m"


def test_a_failed_trials_line_is_the_errors_own(tmp_path):
    """Tune writes the error into the driver's copy of the trial at once, into the storage
    later: the line comes from the first, then the second; the exception's line if any."""
    from types import SimpleNamespace

    from gustrun.trial_errors import error_line as _error_line

    local, stored = tmp_path / "local", tmp_path / "stored"
    local.mkdir()
    stored.mkdir()
    (local / "error.txt").write_text(
        "Failure # 1 (occurred at 2026-12-17_06-13-46)\n"
        "The actor died unexpectedly before finishing this task.\n\tclass_name: GustTrial\n"
        "The actor died because its node has died. Node Id: 33dc\n"
        "\tthe actor's node was terminated unexpectedly: health check failed\n")
    trial = SimpleNamespace(error_file=str(local / "error.txt"), path=str(stored))
    assert _error_line(trial) == ("its process or node was lost (the actor's node was terminated "
                                  "unexpectedly: health check failed)")
    (stored / "error.txt").write_text("Traceback ...\nValueError: bad setting\n  at the end\n")
    assert _error_line(SimpleNamespace(error_file=None, path=str(stored))) == "ValueError: bad setting"
    assert _error_line(SimpleNamespace(error_file=None, path=str(tmp_path / "none"))) == "see error.txt"
    # A node lost while the driver waits on the actor (what CI saw): Ray's words, the cause first.
    (stored / "error.txt").write_text(
        "Traceback ...\nray.exceptions.ActorUnavailableError: The actor 848d is unavailable: "
        "RpcError: Socket closed\n")
    assert _error_line(SimpleNamespace(error_file=None, path=str(stored))).startswith(
        "its process or node was lost (ray.exceptions.ActorUnavailableError: The actor 848d")


def test_an_episode_budget_has_its_eta_after_the_first_episode():
    display, clock, out = _display(live=False)
    clock.now += 5
    display.result("a3c_wind3_seed0", _result(0, 1, 50, 50, 5.0, 1), BUDGET)  # no episode ended
    assert out.getvalue().splitlines()[-1].endswith("10 env steps/s  ETA after its first episode")
