"""algos.console.quiet_known_notices: the known-harmless lines go, everything else shows."""
import gc
import logging
import sys

import pytest

from algos.console import quiet_known_notices


class _Raises:
    def __init__(self, error):
        self.error = error

    def __del__(self):
        raise self.error


@pytest.fixture
def quiet(monkeypatch):
    monkeypatch.delenv("GUSTWIND_VERBOSE", raising=False)
    monkeypatch.setattr(sys, "unraisablehook", sys.unraisablehook)  # restored afterwards
    quiet_known_notices()


def test_a_system_exit_inside_a_finalizer_is_the_process_exiting_not_an_error(quiet, capsys):
    _Raises(SystemExit(1))
    gc.collect()
    assert "Exception ignored" not in capsys.readouterr().err
    _Raises(ValueError("a real one"))
    gc.collect()
    err = capsys.readouterr().err
    assert "Exception ignored" in err and "ValueError: a real one" in err


def test_known_notices_are_dropped_and_other_warnings_kept(quiet, caplog):
    log = logging.getLogger("ray.tune")
    with caplog.at_level(logging.WARNING):
        log.warning("Install gputil for GPU system monitoring.")
        log.warning("something the user should see")
    messages = [r.getMessage() for r in caplog.records]
    assert "something the user should see" in messages
    assert not any("gputil" in m for m in messages)
