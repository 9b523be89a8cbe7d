"""env.wind_adaptive: the training episodes' levels weighted by where the policy falls."""
import collections
import json

import numpy as np
import pytest
from mlflow.tracking import MlflowClient

from gustrun.adaptive_wind import FLOOR, MIN_EPISODES, SLOTS, STEP_SLOTS, WINDOW, AdaptiveWind
from algos import metrics as M
from gustrun.report import RunData, make_report, wind_draws_markdown
from gustrun.trainable import walked_in_training
from gustrun.schema import STATE_FILE, ExperimentError, load_experiment
from gw_exp_helpers import TINY_DDPG, gustwind


def test_the_levels_it_falls_in_take_the_draws():
    wind = AdaptiveWind()
    assert wind.draw_list([0, 3, 6]) == [0] * 7 + [3] * 7 + [6] * 7  # none tried: even
    for _ in range(MIN_EPISODES):
        wind.record(0, 0.0)   # level 0 mastered
        wind.record(3.0, 0.0)  # a float level (the episode facts are floats)
        wind.record(6, 1.0)   # level 6 falls every time
    weights = wind.weights([0, 3, 6, 6])
    assert weights == {0: FLOOR, 3: FLOOR, 6: pytest.approx(1 + FLOOR)}
    drawn = wind.draw_list([0, 3, 6])
    assert drawn.count(0) == drawn.count(3) == 2 and drawn.count(6) == 17 and len(drawn) <= SLOTS + 1
    # Half the recent level-3 episodes fall: its weight is FLOOR + 0.5.
    for fell in [1.0, 0.0] * 25:
        wind.record(3, fell)
    assert wind.weights([3])[3] == pytest.approx(FLOOR + 0.5)
    # A level below MIN_EPISODES counts as never mastered; every level is drawn at least once.
    wind.record(5, 0.0)
    assert wind.weights([5])[5] == pytest.approx(1 + FLOOR)
    assert set(AdaptiveWind({"0": [0] * 50, "6": [0] * 50}).draw_list(range(7))) == set(range(7))
    # The record survives a checkpoint.
    again = AdaptiveWind(wind.state())
    assert again.weights(range(7)) == wind.weights(range(7))


def test_the_floor_sets_how_often_a_mastered_level_is_still_drawn():
    record = {"0": [0] * WINDOW, "6": [1] * WINDOW}  # level 0 mastered, level 6 never
    half = AdaptiveWind(record, floor=1.0)
    assert half.weights([0, 6]) == {0: pytest.approx(1.0), 6: pytest.approx(2.0)}
    drawn = half.draw_list([0, 6])
    # drawn half as often (7 and 13 of the 20 slots), where 0.1 gives it 1/12
    assert (drawn.count(0), drawn.count(6)) == (round(SLOTS / 3), round(2 * SLOTS / 3))
    assert AdaptiveWind(record).draw_list([0, 6]).count(0) < drawn.count(0)
    # Floor 0: a mastered level keeps its one entry, and every level mastered draws evenly.
    none = AdaptiveWind(record, floor=0.0)
    assert none.draw_list([0, 6]).count(0) == 1
    assert AdaptiveWind({"0": [0] * WINDOW, "6": [0] * WINDOW}, floor=0.0).draw_list(
        [0, 6]) == [0] * (SLOTS // 2) + [6] * (SLOTS // 2)


def test_weights_of_env_steps_draw_the_short_episodes_more_often():
    wind = AdaptiveWind(per_env_step=True)
    for _ in range(MIN_EPISODES):
        wind.record(0, 0.0, 400)  # mastered, the whole 10 s
        wind.record(6, 1.0, 40)   # falls after a second
    weights = wind.weights([0, 6])
    assert weights == {0: pytest.approx(FLOOR / 400), 6: pytest.approx((1 + FLOOR) / 40)}
    drawn = wind.draw_list([0, 6])
    assert drawn.count(0) == 1 and drawn.count(6) == round(STEP_SLOTS * weights[6] / sum(weights.values()))
    # The env steps each level trains then follow the weights of episodes: 400 : 99 x 40.
    by_episode = AdaptiveWind(wind.state()).weights([0, 6])  # the same record, of episodes
    assert by_episode == {0: pytest.approx(FLOOR), 6: pytest.approx(1 + FLOOR)}
    # A level with no lengths yet takes the others' mean length; the old record (a list of
    # falls per level, before lengths were kept) still loads.
    assert wind.weights([3])[3] == pytest.approx((1 + FLOOR) / 220)
    old = AdaptiveWind({"0": [0] * 20, "6": [1] * 20}, per_env_step=True)
    assert old.weights([0, 6]) == {0: pytest.approx(FLOOR), 6: pytest.approx(1 + FLOOR)}


def test_the_tests_score_replaces_the_falls_of_the_levels_tested():
    wind = AdaptiveWind(per_env_step=True)
    for _ in range(MIN_EPISODES):
        wind.record(0, 1.0, 400)  # exploring, it falls at level 0 too
        wind.record(6, 1.0, 40)
    assert wind.weights([0, 6])[0] == pytest.approx((1 + FLOOR) / 400)
    wind.tested.update({0: 0.0, 6: 1.0})  # the deterministic policy walks at 0, not at 6
    assert wind.weights([0, 6]) == {0: pytest.approx(FLOOR / 400),
                                    6: pytest.approx((1 + FLOOR) / 40)}
    again = AdaptiveWind(wind.state(), per_env_step=True)
    assert again.tested == {0: 0.0, 6: 1.0} and again.weights([0, 6]) == wind.weights([0, 6])


def test_the_report_gives_each_levels_share_of_the_env_steps_draws_and_falls():
    # Four episodes: two at level 0 of 500 steps each, two at level 6 that fell after 50.
    r = RunData("a", "crossq", 3, 0, np.zeros(4),
                iter_episodes=np.array([2.0, 4.0]), iter_env_steps=np.array([550.0, 1100.0]),
                test_at_episodes=np.array([2.0, 4.0]),
                wind_episodes=np.array([[1, 0, 500], [2, 6, 50], [3, 0, 500], [4, 6, 50]]),
                wind_share={0: np.array([0.5, 0.25]), 6: np.array([0.5, 0.75])},
                wind_falls={0: np.array([0.0, 0.0]), 6: np.array([1.0, 1.0])})
    text = wind_draws_markdown([r])
    assert "(steps / draws / falls, %)" in text
    # 500 of 550 env steps at level 0 (91 %), 50 at level 6 (9 %), whatever the draws.
    assert "| 550 | 2 | 91 / 50 / 0 | 9 / 50 / 100 |" in text
    assert "| 1,100 | 4 | 91 / 25 / 0 | 9 / 75 / 100 |" in text
    assert wind_draws_markdown([RunData("b", "crossq", 3, 0, np.zeros(4))]) is None


def test_a_training_episode_is_judged_as_the_tests_judge_walking():
    walk = {M.EPISODE_FELL: 0.0, M.EPISODE_FLIGHT_FRACTION: 0.02,
            M.EPISODE_ALTERNATING_STEPS: 12.0, M.EPISODE_MEAN_FORWARD_SPEED_MPS: 0.45,
            M.EPISODE_MAX_ABS_Y_M: 0.1}
    assert walked_in_training(walk, leg_length_m=0.21) is True
    assert walked_in_training({**walk, M.EPISODE_FELL: 1.0}, 0.21) is False
    assert walked_in_training({**walk, M.EPISODE_MEAN_FORWARD_SPEED_MPS: 0.0}, 0.21) is False  # stood
    assert walked_in_training({**walk, M.EPISODE_MAX_ABS_Y_M: 0.6}, 0.21) is False  # off the path
    assert walked_in_training({**walk, M.EPISODE_MEAN_FORWARD_SPEED_MPS: 1.2}, 0.21) is False  # ran
    missing = dict(walk)
    del missing[M.EPISODE_MAX_ABS_Y_M]
    assert walked_in_training(missing, 0.21) is None


BASE = """
name: adaptive
env: {wind_levels: [3], wind_adaptive: true, settings: {episode_wind_levels: [0, 6]}}
""" + TINY_DDPG + """seeds: [0]
budget: {env_steps: 600, iteration_env_steps: 100}
checkpoint: {every_iterations: 3, select: test, test_episodes: 1}
evaluation: {episodes: 0, video: false}
resources: {local_num_cpus: 1}
"""


@pytest.mark.parametrize("text, where", [
    ("name: x\nenv: {wind_adaptive_score: not_walking}\nalgorithms: [{name: ddpg}]\n",
     "env.wind_adaptive_score"),
    ("name: x\nenv: {wind_adaptive_share: env_steps}\nalgorithms: [{name: ddpg}]\n",
     "env.wind_adaptive_share"),
    ("name: x\nenv: {wind_adaptive: true, wind_adaptive_score: tests, settings: "
     "{episode_wind_levels: [0, 6]}}\nalgorithms: [{name: ddpg}]\ncheckpoint: "
     "{select: test, test_episodes: 0}\n", "env.wind_adaptive_score"),
    ("name: x\nenv: {wind_adaptive: true, wind_adaptive_score: walks, settings: "
     "{episode_wind_levels: [0, 6]}}\nalgorithms: [{name: ddpg}]\n", "wind_adaptive_score"),
    ("name: x\nenv: {wind_adaptive_floor: 1}\nalgorithms: [{name: ddpg}]\n",
     "env.wind_adaptive_floor"),
    (BASE.replace("wind_adaptive: true,", "wind_adaptive: true, wind_adaptive_floor: -0.5,"),
     "env.wind_adaptive_floor: must be a finite number >= 0"),
    (BASE.replace("wind_adaptive: true,", "wind_adaptive: true, wind_adaptive_floor: .nan,"),
     "env.wind_adaptive_floor: must be a finite number >= 0"),
    (BASE.replace("settings: {episode_wind_levels: [0, 6]}", "settings: {}"), "env.wind_adaptive"),
    (BASE.replace("select: test", "select: return"), "needs checkpoint.select: test"),
])
def test_a_wind_adaptive_without_levels_to_weigh_or_with_the_return_rule_is_refused(
        tmp_path, text, where):
    (tmp_path / "a.yaml").write_text(text)
    with pytest.raises(ExperimentError, match=where):
        load_experiment(str(tmp_path / "a.yaml"))


@pytest.mark.slow
def test_a_trial_weights_its_levels_by_its_falls(tmp_path):
    """A tiny net falls at both levels, so after MIN_EPISODES episodes at each the two are
    drawn alike; the shares are logged every iteration and sum to 1."""
    (tmp_path / "adaptive.yaml").write_text(BASE)
    out = gustwind("train", "adaptive.yaml", "--local", cwd=tmp_path)
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-3000:]
    client = MlflowClient(f"sqlite:///{tmp_path}/mlflow.db")
    exp = client.get_experiment_by_name("adaptive")
    (run,) = client.search_runs([exp.experiment_id], filter_string="tags.role = 'trial'")

    def history(key):
        return [m.value for m in sorted(client.get_metric_history(run.info.run_id, key),
                                        key=lambda m: m.step)]

    low, high = history("train/wind_share/level0"), history("train/wind_share/level6")
    assert len(low) == len(high) == 6
    assert all(a + b == pytest.approx(1.0) for a, b in zip(low, high))
    assert low[0] == high[0] == 0.5  # nothing recorded yet: even
    # Every episode's level and fall was recorded: the tiny net falls at both levels.
    assert history("train/wind_falls/level0")[-1] == history("train/wind_falls/level6")[-1] == 1.0
    assert low[-1] == high[-1] == 0.5  # both fall alike: still even
    assert set(history("env/walking_rate")) == {0.0}  # judged every iteration: no walk yet
    assert set(run.data.metrics) >= {"checkpoint_test/level0/walking_rate",
                                     "checkpoint_test/level6/walking_rate"}
    # Each training episode's level is tracked, and the report counts its env steps.
    levels = history("episode/wind_level")
    assert len(levels) == len(history("episode/return")) and set(levels) == {0.0, 6.0}
    paths = make_report("adaptive", tracking_uri=f"sqlite:///{tmp_path}/mlflow.db",
                        out_dir=str(tmp_path / "report"), log_to_mlflow=False)
    (draws,) = [p for p in paths if p.endswith("wind_draws.md")]
    assert "(steps / draws / falls, %)" in open(draws).read()
    # The record goes into every checkpoint (a --resume goes on with it): the last one's
    # holds the last 50 episodes of each level, each a fall here.
    (last,) = sorted(tmp_path.glob("runs/**/checkpoint_*/" + STATE_FILE))[-1:]
    record = json.loads(last.read_text())["adaptive_wind"]
    assert set(record) == {"0", "6"} and all(set(r["falls"]) == {1} for r in record.values())
    counts = collections.Counter(levels)
    assert all(len(record[str(lv)]["falls"]) == len(record[str(lv)]["lengths"])
               == min(WINDOW, counts[float(lv)]) for lv in (0, 6))


@pytest.mark.slow
def test_a_resumed_trial_goes_on_with_its_record(tmp_path):
    """--resume restores the falls record from the checkpoint: with a record written in
    (level 0 never fell, level 6 always did) the first iteration after it draws level 6
    more often, where a record lost would draw the two alike, and by the trial's floor (1:
    level 0 a third of the draws, where the default 0.1 gives it a tenth)."""
    (tmp_path / "adaptive.yaml").write_text(BASE.replace(
        "wind_adaptive: true,", "wind_adaptive: true, wind_adaptive_floor: 1.0,"))
    assert gustwind("train", "adaptive.yaml", "--local", cwd=tmp_path).returncode == 0
    planted = {"0": [0] * WINDOW, "6": [1] * WINDOW}
    states = list(tmp_path.glob("runs/**/checkpoint_*/" + STATE_FILE))
    assert states
    for path in states:
        state = json.loads(path.read_text())
        state["adaptive_wind"] = planted
        path.write_text(json.dumps(state))
    out = gustwind("train", "adaptive.yaml", "--local", "--resume",
                   "--set", "budget.env_steps=800", cwd=tmp_path)
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-3000:]
    client = MlflowClient(f"sqlite:///{tmp_path}/mlflow.db")
    (run,) = client.search_runs([client.get_experiment_by_name("adaptive").experiment_id],
                                filter_string="tags.role = 'trial'")
    low = [m.value for m in sorted(client.get_metric_history(
        run.info.run_id, "train/wind_share/level0"), key=lambda m: m.step)]
    drawn = AdaptiveWind(planted, floor=1.0).draw_list([0, 6])
    assert len(low) == 8 and low[6] == pytest.approx(drawn.count(0) / len(drawn))
    assert 0.3 < low[6] < 0.4
    assert run.data.params["spec.env.wind_adaptive_floor"] == "1.0"


@pytest.mark.slow
def test_the_not_walking_score_counts_every_episode_that_does_not_walk(tmp_path):
    """Episodes of 0.25 s in calm air end at the time limit, standing: none falls, none
    walks. The not_walking score counts each against its level, where falls would count
    none."""
    (tmp_path / "adaptive.yaml").write_text(BASE.replace(
        "wind_adaptive: true,", "wind_adaptive: true, wind_adaptive_score: not_walking,").replace(
        "settings: {episode_wind_levels: [0, 6]}",
        "settings: {episode_wind_levels: [0, 6], episode_duration_s: 0.25}"))
    out = gustwind("train", "adaptive.yaml", "--local", "--set", "budget.env_steps=300",
                   cwd=tmp_path)
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-3000:]
    client = MlflowClient(f"sqlite:///{tmp_path}/mlflow.db")
    (run,) = client.search_runs([client.get_experiment_by_name("adaptive").experiment_id],
                                filter_string="tags.role = 'trial'")
    assert {k for k in run.data.metrics if k.startswith("train/wind_")} == {
        "train/wind_share/level0", "train/wind_share/level6",
        "train/wind_not_walking/level0", "train/wind_not_walking/level6"}
    assert run.data.metrics["train/wind_not_walking/level0"] == 1.0  # a tiny net walks nowhere
    fall_rates = [m.value for m in client.get_metric_history(run.info.run_id, "env/fall_rate")]
    assert fall_rates and max(fall_rates) < 1.0  # ... though not every episode fell
    paths = make_report("adaptive", tracking_uri=f"sqlite:///{tmp_path}/mlflow.db",
                        out_dir=str(tmp_path / "report"), log_to_mlflow=False)
    (draws,) = [p for p in paths if p.endswith("wind_draws.md")]
    assert "(steps / draws / not walking, %)" in open(draws).read()


@pytest.mark.slow
def test_the_tests_score_weighs_the_levels_by_the_checkpoint_tests(tmp_path):
    """The tiny net's tests walk at no level: after the first test every tested level's
    score is 1 (its weight 1 + FLOOR), the levels drawn alike; the record keeps them."""
    (tmp_path / "adaptive.yaml").write_text(BASE.replace(
        "wind_adaptive: true,", "wind_adaptive: true, wind_adaptive_score: tests, "
        "wind_adaptive_share: env_steps,"))
    out = gustwind("train", "adaptive.yaml", "--local", cwd=tmp_path)
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-3000:]
    (last,) = sorted(tmp_path.glob("runs/**/checkpoint_*/" + STATE_FILE))[-1:]
    record = json.loads(last.read_text())["adaptive_wind"]
    assert record["tested"] == {"0": 1.0, "6": 1.0}
