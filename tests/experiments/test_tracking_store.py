"""Opening a new SQLite tracking store from several processes at once (gustrun.tracking)."""
import multiprocessing

from mlflow.tracking import MlflowClient

PROCESSES = 4


def _open(uri, barrier, results, ours):
    from gustrun.tracking import check_reachable  # imported first: the opening is what races

    barrier.wait()  # all at once: MLflow creates a new store's tables on first use
    try:
        if ours:
            check_reachable(uri)
        else:  # a process that takes no lock (an `mlflow ui`, a user's script)
            MlflowClient(uri).search_experiments(max_results=1)
        results.put((ours, "ok"))
    except Exception as e:  # noqa: BLE001 - reported to the test
        results.put((ours, str(e)[:300]))


def test_trainings_that_open_a_new_store_at_once_all_get_it(tmp_path):
    """Two `gustwind train` (or a job and the script polling its store) that start on a new
    store at once: MLflow's table creation collides (measured: 3 of 4 processes failed with
    "table ... already exists", "duplicate column name" or an alembic version mismatch);
    gustwind's check takes a lock and tries again, so each of its processes gets the store,
    beside a process that takes no lock, and the store works afterwards."""
    ctx = multiprocessing.get_context("spawn")
    for attempt in range(3):
        uri = f"sqlite:///{tmp_path}/mlflow{attempt}.db"
        barrier, results = ctx.Barrier(PROCESSES + 1), ctx.Queue()
        procs = [ctx.Process(target=_open, args=(uri, barrier, results, i < PROCESSES))
                 for i in range(PROCESSES + 1)]
        for p in procs:
            p.start()
        for p in procs:
            p.join(timeout=120)
        got = [results.get(timeout=5) for _ in procs]
        assert [r for ours, r in got if ours] == ["ok"] * PROCESSES, got
        client = MlflowClient(uri)
        run = client.create_run(client.create_experiment("after"))
        client.log_metric(run.info.run_id, "m", 1.0)
        assert client.get_run(run.info.run_id).data.metrics == {"m": 1.0}
