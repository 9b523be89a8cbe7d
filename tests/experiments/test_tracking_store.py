"""Opening a new SQLite tracking store from several processes at once (gustrun.tracking)."""
import multiprocessing
import time

import pytest
from mlflow.tracking import MlflowClient

from gustrun import tracking

PROCESSES = 4


def _open(uri, barrier, results):
    from gustrun.tracking import check_reachable  # imported first: the opening is what races

    barrier.wait()  # all at once: MLflow creates a new store's tables on first use
    try:
        check_reachable(uri)
        results.put("ok")
    except Exception as e:  # noqa: BLE001 - reported to the test
        results.put(str(e)[:300])


def test_trainings_that_open_a_new_store_at_once_all_get_it(tmp_path):
    """Two `gustwind train` (or a job and a `gustwind report` of its store) that start on a
    new store at once: MLflow's table creation collides (measured without the lock: 3 of 4
    processes failed with "table ... already exists", "duplicate column name" or an alembic
    version mismatch); gustwind's processes take a lock, so one creates the tables and the
    others wait for it, each gets the store, and the store works afterwards. (A process that
    takes no lock and creates the same store at the same moment can still break it for good,
    as measured: an ``_alembic_tmp_experiments`` table left behind that every later migration
    trips on; that is MLflow's race, and why the cluster tests poll a job's store through
    ``check_reachable``.)"""
    ctx = multiprocessing.get_context("spawn")
    for attempt in range(3):
        uri = f"sqlite:///{tmp_path}/mlflow{attempt}.db"
        barrier, results = ctx.Barrier(PROCESSES), ctx.Queue()
        procs = [ctx.Process(target=_open, args=(uri, barrier, results)) for _ in range(PROCESSES)]
        for p in procs:
            p.start()
        for p in procs:
            p.join(timeout=180)
        got = [results.get(timeout=5) for _ in procs]
        assert got == ["ok"] * PROCESSES, got
        client = MlflowClient(uri)
        run = client.create_run(client.create_experiment("after"))
        client.log_metric(run.info.run_id, "m", 1.0)
        assert client.get_run(run.info.run_id).data.metrics == {"m": 1.0}


def test_a_file_that_is_not_a_store_is_refused_at_once(tmp_path):
    """The tries again are for other processes' table creation only: a file that is no
    SQLite database is refused on the first try, with the one-line error naming the URI."""
    bad = tmp_path / "notes.db"
    bad.write_text("these are my notes, not a database\n" * 100)
    uri = f"sqlite:///{bad}"
    start = time.monotonic()
    with pytest.raises(tracking.TrackingError) as err:
        tracking.check_reachable(uri)
    assert time.monotonic() - start < tracking.STORE_OPEN_TIMEOUT_S / 2
    message = str(err.value)
    assert uri in message and "not a database" in message and "\n" not in message
    assert bad.read_text().startswith("these are my notes")  # nothing written over it
