"""checkpoint.select: test: the best checkpoint is the one whose deterministic test returned
most, not the one with the best training return(100) (noise and falls included)."""
import json
import math
import re

import pytest
from mlflow.tracking import MlflowClient

from gustrun.trainable import TEST_WALK_WEIGHT, UNSCORED
from gw_exp_helpers import TINY_DDPG, gustwind

pytestmark = pytest.mark.slow

EXPERIMENT = """
name: select
env: {wind_levels: [3]}
""" + TINY_DDPG + """seeds: [0]
budget: {env_steps: 600, iteration_env_steps: 100}
checkpoint: {every_iterations: 2, select: test, test_episodes: 2}
evaluation: {episodes: 1, video: false}
resources: {local_num_cpus: 1}
"""


def _train_one_trial(tmp_path, name: str, text: str):
    """`gustwind train NAME.yaml --local` in tmp_path; the MLflow client and the trial's run."""
    (tmp_path / f"{name}.yaml").write_text(text)
    out = gustwind("train", f"{name}.yaml", "--local", cwd=tmp_path)
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-3000:]
    client = MlflowClient(f"sqlite:///{tmp_path}/mlflow.db")
    exp = client.get_experiment_by_name(name)
    (run,) = client.search_runs([exp.experiment_id], filter_string="tags.role = 'trial'")
    return client, run


def test_the_best_checkpoint_is_the_best_tested(tmp_path):
    (tmp_path / "select.yaml").write_text(EXPERIMENT)
    out = gustwind("train", "select.yaml", "--local", cwd=tmp_path)
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-3000:]
    client = MlflowClient(f"sqlite:///{tmp_path}/mlflow.db")
    exp = client.get_experiment_by_name("select")
    (run,) = client.search_runs([exp.experiment_id], filter_string="tags.role = 'trial'")
    tests = client.get_metric_history(run.info.run_id, "checkpoint_test/return_mean")
    iterations = client.get_metric_history(run.info.run_id, "train/iteration")
    # One test per periodic checkpoint: iterations 2, 4 and 6 of the 6.
    assert len(iterations) == 6 and len(tests) == 3, (len(iterations), len(tests))
    episodes = client.get_metric_history(run.info.run_id, "checkpoint_test/episodes")
    assert {m.value for m in episodes} == {2.0}
    # The checkpoints Tune kept: the best by the test's return, and the last.
    kept = [json.loads(p.read_text()) for p in
            tmp_path.glob("runs/select/*/ddpg-D_*/checkpoint_*/gustrun_trial.json")]
    test_scores = client.get_metric_history(run.info.run_id, "checkpoint_test/score")
    walked = client.get_metric_history(run.info.run_id, "checkpoint_test/walking_rate")
    # The score ranks walking first, then the return: TEST_WALK_WEIGHT x walked + return.
    assert len(test_scores) == len(walked) == 3
    for score, test, walk in zip(test_scores, tests, walked):
        assert score.value == pytest.approx(TEST_WALK_WEIGHT * walk.value + test.value)
    best = max(m.value for m in test_scores)
    assert any(abs(k["test_score"] - best) < 1e-9 for k in kept), ([k["test_score"] for k in kept], best)
    assert all(k["test_score"] is not None for k in kept)
    # A trial folder given to evaluate / export / init means that checkpoint, not the one
    # with the best training return.
    from gustrun.evaluate import find_checkpoint, read_checkpoint_state

    (trial,) = tmp_path.glob("runs/select/*/ddpg-D_*")
    chosen = read_checkpoint_state(find_checkpoint(str(trial)))
    assert chosen["test_score"] == pytest.approx(best) == chosen["checkpoint_score"]
    # Before the first test Tune got a finite checkpoint score (no TensorBoard NaN/Inf noise).
    (result_file,) = tmp_path.glob("runs/select/*/ddpg-D_*/result.json")
    scores = [json.loads(line)["checkpoint_score"] for line in result_file.read_text().splitlines()]
    assert len(scores) == 6 and all(math.isfinite(x) for x in scores), scores
    assert scores[0] == UNSCORED and scores[1] > UNSCORED, scores
    assert "NaN or Inf found" not in out.stdout + out.stderr
    # The report tells when the tested policy first walked (the tiny net does not: "not yet").
    out = gustwind("report", "select", "--out", "report", cwd=tmp_path)
    assert out.returncode == 0, out.stderr[-2000:]
    md = (tmp_path / "report" / "checkpoint_tests.md").read_text()
    row = [line for line in md.splitlines() if line.startswith("| proposed method (D) | 3 | 0 |")]
    assert len(row) == 1 and row[0].split(" | ")[3] == "3", md  # three checkpoints tested


def test_under_the_papers_rule_the_best_by_test_is_kept_and_evaluated_beside(tmp_path):
    """select: return keeps the best-return checkpoint (the paper's rule); with checkpoint
    tests (here stopped early: checkpoint.test_stop_below) the trial also carries the best checkpoint by test (test_chosen/ in every
    checkpoint), which is evaluated after training beside the kept one and reported."""
    from gustrun.trainable import GustTrial

    (tmp_path / "paper.yaml").write_text(
        EXPERIMENT.replace("name: select", "name: paper").replace("select: test", "select: return")
        .replace("test_episodes: 2", "test_episodes: 2, test_stop_below: 1.0"))
    out = gustwind("train", "paper.yaml", "--local", cwd=tmp_path)
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-3000:]
    client = MlflowClient(f"sqlite:///{tmp_path}/mlflow.db")
    exp = client.get_experiment_by_name("paper")
    (run,) = client.search_runs([exp.experiment_id], filter_string="tags.role = 'trial'")
    scores = client.get_metric_history(run.info.run_id, "checkpoint_test/score")
    # test_stop_below 1.0: each test stops at its first episode that does not walk (a
    # 600-step policy does not), and counts only that one.
    episodes = client.get_metric_history(run.info.run_id, "checkpoint_test/episodes")
    assert [m.value for m in episodes] == [1.0, 1.0, 1.0]
    steps = {m.step: m.value for m in client.get_metric_history(run.info.run_id, "train/env_steps")}
    assert len(scores) == 3
    best = max(scores, key=lambda m: m.value)  # the first of equal scores stays
    best = next(m for m in scores if m.value == best.value)
    chosen = sorted(tmp_path.glob("runs/paper/*/ddpg-D_*/checkpoint_*/test_chosen/gustrun_trial.json"))
    assert chosen, "no checkpoint carries the test-chosen one"
    latest = json.loads(chosen[-1].read_text())
    assert latest["test_score"] == pytest.approx(best.value)
    assert latest["env_steps"] == steps[best.step]
    assert latest["spec"]["trial"] == "ddpg-D_wind3_seed0"
    metrics = client.get_run(run.info.run_id).data.metrics
    assert metrics["eval_test_chosen/train_env_steps"] == latest["env_steps"]
    assert metrics["eval_test_chosen/train_episodes"] == latest["episodes"]
    assert metrics["eval_test_chosen/episodes"] == 1.0  # evaluation episodes, as eval/episodes
    assert 0.0 <= metrics["eval_test_chosen/survival_rate"] <= 1.0
    assert "eval_test_chosen/distance_m_mean" in metrics and "eval/distance_m_mean" in metrics
    arts = [a.path for a in client.list_artifacts(run.info.run_id, "checkpoints")]
    assert "checkpoints/test_chosen" in arts and "checkpoints/best" in arts, arts
    # It is a checkpoint of its own: evaluate reads it, and a restored trial holds it again.
    out = gustwind("evaluate", str(chosen[-1].parent), "--episodes", "1", cwd=tmp_path)
    assert out.returncode == 0, out.stderr[-2000:]
    trial = GustTrial.__new__(GustTrial)
    trial._load_test_chosen(str(chosen[-1].parent.parent))
    assert trial.test_chosen["test_score"] == pytest.approx(best.value)
    assert trial.test_chosen["module"] and all(
        hasattr(v, "shape") for v in trial.test_chosen["module"].values())
    out = gustwind("report", "paper", "--out", "report", cwd=tmp_path)
    assert out.returncode == 0, out.stderr[-2000:]
    md = (tmp_path / "report" / "figure12.md").read_text()
    assert "## Beside it: the best checkpoint by test" in md, md


def test_tests_between_checkpoints_save_only_a_new_best(tmp_path):
    """checkpoint.test_every_iterations: 1 tests the policy after every iteration while the
    periodic checkpoints stay every 3; a test between them writes a checkpoint only when it
    scores best so far, and the kept checkpoint is the best tested."""
    client, run = _train_one_trial(tmp_path, "between", EXPERIMENT.replace(
        "name: select", "name: between")
        .replace("every_iterations: 2,", "every_iterations: 3, test_every_iterations: 1,"))
    scores = [m.value for m in client.get_metric_history(run.info.run_id, "checkpoint_test/score")]
    assert len(scores) == 6, scores  # a test after each of the 6 iterations
    (result_file,) = tmp_path.glob("runs/between/*/ddpg-D_*/result.json")
    results = [json.loads(line) for line in result_file.read_text().splitlines()]
    asked = [r["should_checkpoint"] for r in results]
    new_best = [s > max(scores[:i], default=-math.inf) for i, s in enumerate(scores)]
    assert asked == new_best, (asked, scores)
    assert not all(new_best), scores  # so that the count below tells saving from not
    # Checkpoints written: the periodic ones (iterations 3 and 6) and each new best between.
    written = {3, 6} | {i + 1 for i, best in enumerate(new_best) if best}
    (trial_dir,) = tmp_path.glob("runs/between/*/ddpg-D_*")
    indices = [int(p.name.split("_")[1]) for p in trial_dir.glob("checkpoint_*")]
    assert max(indices) + 1 == len(written), (sorted(indices), written)
    kept = [json.loads(p.read_text())["test_score"] for p in trial_dir.glob("checkpoint_*/gustrun_trial.json")]
    assert max(kept) == pytest.approx(max(scores)), (kept, scores)


def test_tests_on_two_processes_decide_what_one_does(tmp_path):
    """checkpoint.test_workers: 2 plays each test's episodes two at a time, the trial's
    process and an episode worker beside it; the tests report what one process reports."""
    series = {}
    for workers in (1, 2):
        name = f"workers{workers}"
        client, run = _train_one_trial(tmp_path, name, EXPERIMENT.replace(
            "name: select", f"name: {name}")
            .replace("test_episodes: 2", f"test_episodes: 3, test_workers: {workers}"))
        series[workers] = {key: [m.value for m in client.get_metric_history(run.info.run_id, key)]
                           for key in ("checkpoint_test/episodes", "checkpoint_test/return_mean",
                                       "checkpoint_test/length_mean",
                                       "checkpoint_test/walking_rate",
                                       "checkpoint_test/episodes_on_workers")}
    assert series[1]["checkpoint_test/episodes"] == [3.0, 3.0, 3.0]
    # Of each test's 3 episodes the worker played one: rounds (0 | 1) and (2).
    assert series[1].pop("checkpoint_test/episodes_on_workers") == []
    assert series[2].pop("checkpoint_test/episodes_on_workers") == [1.0, 1.0, 1.0]
    for key, values in series[1].items():
        assert series[2][key] == pytest.approx(values, rel=1e-5), key


def test_tests_turn_the_wind_to_each_direction(tmp_path):
    """checkpoint.test_wind_directions: each level's test runs its episodes in each direction;
    the level counts them all and each cell is logged, its wind really turned (the same
    episodes with the wind from behind and head-on end apart)."""
    client, run = _train_one_trial(tmp_path, "turn", EXPERIMENT.replace("name: select", "name: turn")
                                   .replace("env: {wind_levels: [3]}", "env: {wind_levels: [6]}")
                                   .replace("test_episodes: 2",
                                            "test_episodes: 1, test_wind_levels: [0, 6], "
                                            "test_wind_directions: [head, tail]"))

    def history(key):
        return [m.value for m in sorted(client.get_metric_history(run.info.run_id, key),
                                        key=lambda m: m.step)]

    assert history("checkpoint_test/episodes") == [4.0, 4.0, 4.0]
    assert history("checkpoint_test/level6/episodes") == [2.0, 2.0, 2.0]
    head = history("checkpoint_test/level6/head/distance_m_mean")
    tail = history("checkpoint_test/level6/tail/distance_m_mean")
    assert len(head) == len(tail) == 3 and all(t > h for h, t in zip(head, tail)), (head, tail)
    # In calm air the direction changes nothing.
    assert (history("checkpoint_test/level0/head/distance_m_mean")
            == history("checkpoint_test/level0/tail/distance_m_mean"))
    cells = [history(f"checkpoint_test/level{lv}/{d}/walking_rate")
             for lv in (0, 6) for d in ("head", "tail")]
    assert history("checkpoint_test/walking_rate_min") == [min(c) for c in zip(*cells)]
    # The report gives each test's walks per level and direction.
    out = gustwind("report", "turn", "--no-mlflow", "--out", "rep", cwd=tmp_path)
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-3000:]
    md = (tmp_path / "rep" / "checkpoint_levels.md").read_text()
    assert "Walked of the episodes in each direction (head, tail):" in md, md
    rows = re.findall(r"^\| [\d,]+ \| [01]/1 [01]/1 \| [01]/1 [01]/1 \| (?:yes)? \|$", md, re.M)
    assert len(rows) == 3, md  # one a test, level 0 then 6, head then tail
