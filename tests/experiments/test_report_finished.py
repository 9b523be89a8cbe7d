"""`gustwind report --finished-only` leaves out trials still training or interrupted (a grid
run method by method is reported while its next method trains)."""
import pytest
from mlflow.tracking import MlflowClient

from gustrun.report import ReportError
from gustrun.report.runs import load_runs


def _trial(client, exp_id, method, seed, status):
    run = client.create_run(exp_id, tags={"role": "trial", "method": method, "wind_level": "3",
                                          "seed": str(seed)})
    for episode in range(1, 4):
        client.log_metric(run.info.run_id, "episode/return", float(episode), step=episode)
    client.set_terminated(run.info.run_id, status=status)
    return run.info.run_id


def test_finished_only_keeps_the_finished_trials(tmp_path):
    client = MlflowClient(f"sqlite:///{tmp_path}/mlflow.db")
    exp_id = client.create_experiment("grid")
    done = {_trial(client, exp_id, "ddpg-B", s, "FINISHED") for s in range(3)}
    _trial(client, exp_id, "ddpg-C", 0, "RUNNING")
    _trial(client, exp_id, "ddpg-C", 1, "KILLED")
    _, _, everything = load_runs(client, "grid", all_grids=True)
    assert len(everything) == 5
    _, _, finished = load_runs(client, "grid", all_grids=True, finished_only=True)
    assert {r.run_id for r in finished} == done and {r.method for r in finished} == {"ddpg-B"}


def test_finished_only_with_nothing_finished_says_so(tmp_path):
    client = MlflowClient(f"sqlite:///{tmp_path}/mlflow.db")
    exp_id = client.create_experiment("grid")
    _trial(client, exp_id, "ddpg-C", 0, "RUNNING")
    with pytest.raises(ReportError, match="no finished trial runs yet"):
        load_runs(client, "grid", all_grids=True, finished_only=True)
