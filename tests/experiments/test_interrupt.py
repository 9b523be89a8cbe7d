"""Ctrl-C (SIGINT) on `gustwind train` mid-grid: the running trial is paused, the one still
queued is queued (not FAILED), the grid's MLflow run is KILLED, and the CLI says how to go on."""
import signal
import subprocess
import time

import pytest
from mlflow.tracking import MlflowClient

from gw_exp_helpers import GUSTWIND, clean_env, kill_tree

pytestmark = pytest.mark.slow

EXPERIMENT = """
name: interrupt
env: {wind_levels: [3]}
algorithms:
  - name: ddpg
    variants: [A]
    settings: {actor_hiddens: [16, 16], critic_hiddens: [16, 16], train_batch_size: 16,
               num_steps_sampled_before_learning_starts: 32, rollout_fragment_length: 25}
seeds: [0, 1]
budget: {env_steps: 1000000, iteration_env_steps: 50}
checkpoint: {every_iterations: 2, test_episodes: 0, select: return}
evaluation: {episodes: 1, video: false}
resources: {local_num_cpus: 1, max_concurrent_trials: 1}
"""


def test_ctrl_c_pauses_the_running_trial_and_keeps_the_queued_one_queued(tmp_path):
    (tmp_path / "interrupt.yaml").write_text(EXPERIMENT)
    log = tmp_path / "log.txt"
    with open(log, "w") as out:
        proc = subprocess.Popen([GUSTWIND, "train", "interrupt.yaml", "--local"], cwd=tmp_path,
                                stdout=out, stderr=subprocess.STDOUT, text=True, env=clean_env())
    try:
        deadline = time.time() + 300
        while "[ddpg-A_wind3_seed0] iter " not in log.read_text():
            assert proc.poll() is None and time.time() < deadline, log.read_text()[-3000:]
            time.sleep(0.5)
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=180) == 1
    finally:
        if proc.poll() is None:
            kill_tree(proc)
    text = log.read_text()
    assert "FAILED" not in text, text[-3000:]
    assert "ddpg-A_wind3_seed0  paused" in text, text[-3000:]
    assert "ddpg-A_wind3_seed1  queued" in text, text[-3000:]
    assert "2 trial(s) did not finish; continue with:" in text and "--resume" in text
    client = MlflowClient(f"sqlite:///{tmp_path}/mlflow.db")
    exp = client.get_experiment_by_name("interrupt")
    (grid,) = client.search_runs([exp.experiment_id], filter_string="tags.role = 'grid'")
    assert grid.info.status == "KILLED"
