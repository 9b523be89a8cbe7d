"""env.wind_force_adaptive: each strong level's training force grown as the policy walks in it."""
import json
import pathlib
import re

import pytest
from mlflow.tracking import MlflowClient

from gustrun.adaptive_force import AdaptiveForce
from gustrun.report import make_report
from gustrun.schema import STATE_FILE, ExperimentError, ForceAdaptiveSpec, load_experiment
from gustwind import info_keys as K
from gustwind.env import GustyBipedEnv
from gw_exp_helpers import TINY_DDPG, gustwind


def _episodes(force, level, n, walked):
    for i in range(n):
        force.record(float(level), walked=i < walked, fell=False)


def _train(tmp_path, experiment, *args):
    """`gustwind train f.yaml --local ARGS` in tmp_path: its output, its trial's MLflow run,
    and a metric's history (by step) of that run."""
    out = gustwind("train", "f.yaml", "--local", *args, cwd=tmp_path)
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-3000:]
    client = MlflowClient(f"sqlite:///{tmp_path}/mlflow.db")
    (run,) = client.search_runs([client.get_experiment_by_name(experiment).experiment_id],
                                filter_string="tags.role = 'trial'")

    def history(key):
        return [m.value for m in sorted(client.get_metric_history(run.info.run_id, key),
                                        key=lambda m: m.step)]

    return out, run, history


def test_a_level_is_raised_when_it_survives_and_lowered_when_it_falls():
    rule = ForceAdaptiveSpec(levels=[5, 6], start=0.5, step=0.1, raise_at=0.4, lower_at=0.1,
                             episodes=10)
    force = AdaptiveForce(rule)
    assert force.scales == {5: 0.5, 6: 0.5}
    assert force.level_force_scales() == [1.0] * 5 + [0.5, 0.5]
    _episodes(force, 5, 9, walked=9)       # not yet judged: 9 of 10 episodes
    force.record(3.0, walked=True, fell=False)  # a level not adapted is not counted
    assert force.update() == {} and force.scales[5] == 0.5
    _episodes(force, 5, 1, walked=1)       # 10 of 10 walked: up one step
    _episodes(force, 6, 10, walked=3)      # 3 of 10: between the bars, kept
    assert force.update() == {5: 0.6} and force.scales == {5: 0.6, 6: 0.5}
    assert force.counts == {5: [0, 0], 6: [0, 0]}  # each judged level counts afresh
    _episodes(force, 5, 10, walked=0)      # all fell: back down, no lower than start
    assert force.update() == {5: 0.5}
    _episodes(force, 5, 10, walked=0)
    assert force.update() == {} and force.scales[5] == 0.5
    for _ in range(8):                        # up to the level's force and no further
        _episodes(force, 6, 10, walked=4)
        force.update()
    assert force.scales[6] == 1.0 and force.level_force_scales()[6] == 1.0
    # Judged by survival, an episode that stood (no walk, no fall) passes; a fall does not.
    stood = AdaptiveForce(ForceAdaptiveSpec(levels=[6], judge="survived"))
    stood.record(6, walked=False, fell=False)
    stood.record(6, walked=False, fell=True)
    force.record(6, walked=False, fell=False)
    assert stood.counts[6] == [2, 1] and force.counts[6] == [1, 0]
    force.counts[6] = [0, 0]
    # A checkpoint keeps the scales and the counts under way.
    _episodes(force, 5, 4, walked=2)
    again = AdaptiveForce(rule, json.loads(json.dumps(force.state())))
    assert again.scales == force.scales and again.counts == {5: [4, 2], 6: [0, 0]}


def test_judged_by_tests_the_edge_tests_move_the_scales_and_training_episodes_do_not():
    force = AdaptiveForce(ForceAdaptiveSpec(levels=[5, 6], step=0.25, raise_at=0.5,
                                            lower_at=0.25, episodes=1, judge="tests"))
    _episodes(force, 6, 10, walked=10)     # training walks count for nothing under tests
    assert force.counts == {5: [0, 0], 6: [0, 0]} and force.update() == {}
    assert force.judge_tests({5: 0.5, 6: 0.25, 3: 1.0}) == {5: 0.75}  # 6 between the bars
    assert force.judge_tests({5: 1.0, 6: 0.0}) == {5: 1.0}  # 6 at its start: no lower
    assert force.judge_tests({5: 1.0}) == {} and force.scales == {5: 1.0, 6: 0.5}
    assert force.judge_tests({5: 0.0}) == {5: 0.75}


def test_the_env_scales_each_levels_force_by_its_entry():
    env = GustyBipedEnv(wind_level=6)
    try:
        def forces():
            env.reset(seed=3)
            return [env.step(env.action_space.sample() * 0)[4][K.WIND_FORCE_N] for _ in range(5)]

        full = forces()
        env.set_wind_settings({"level_force_scales": [1, 1, 1, 1, 1, 1, 0.6]})
        assert forces() == pytest.approx([0.6 * f for f in full], rel=1e-9)
        env.set_wind_settings({"wind_force_scale": 0.5})  # the two multiply
        assert forces() == pytest.approx([0.3 * f for f in full], rel=1e-9)
        env.set_wind_settings({"wind_force_scale": 1.0, "level_force_scales": [1, 1, 1, 0.2]})
        assert forces() == pytest.approx(full, rel=1e-9)  # beyond the list: the level's force
        for bad in ([1, -0.5], [1, float("nan")], "0.5", [1] * 14):
            with pytest.raises(ValueError, match="level_force_scales must be a list"):
                env.set_wind_settings({"level_force_scales": bad})
    finally:
        env.close()


def test_the_report_gives_each_levels_training_force_beside_its_share_of_the_env_steps():
    import numpy as np

    from gustrun.report import RunData, wind_draws_markdown

    # Level 6's force adapted (half, then 60 %); level 0 blows its full force all along.
    r = RunData("a", "crossq", 3, 0, np.zeros(4),
                iter_episodes=np.array([2.0, 4.0]), iter_env_steps=np.array([550.0, 1100.0]),
                test_at_episodes=np.array([2.0, 4.0]),
                wind_episodes=np.array([[1, 0, 500], [2, 6, 50], [3, 0, 500], [4, 6, 50]]),
                wind_force={6: np.array([0.5, 0.6])})
    text = wind_draws_markdown([r])
    assert "(steps / force, %)" in text and "**force** = the level's training force" in text
    assert "| 550 | 2 | 91 / 100 | 9 / 50 |" in text
    assert "| 1,100 | 4 | 91 / 100 | 9 / 60 |" in text


BASE = """
name: force
env: {wind_levels: [3], settings: {episode_wind_levels: [0, 6]},
      wind_force_adaptive: {levels: [6]}}
""" + TINY_DDPG + """seeds: [0]
budget: {env_steps: 600, iteration_env_steps: 100}
checkpoint: {every_iterations: 3, select: test, test_episodes: 1}
evaluation: {episodes: 0, video: false}
resources: {local_num_cpus: 1}
"""


@pytest.mark.parametrize("old, new, words", [
    ("levels: [6]", "levels: [5]", "env.wind_force_adaptive.levels[0]: level 5 is not one the training episodes draw"),
    ("levels: [6]", "levels: []", "env.wind_force_adaptive.levels: name the levels"),
    ("levels: [6]", "levels: [6, 6]", "env.wind_force_adaptive.levels: duplicate"),
    ("levels: [6]", "levels: [13]", "env.wind_force_adaptive.levels[0]: the level must be a Beaufort level"),
    ("levels: [6]", "levels: [6], start: 0", "env.wind_force_adaptive.start: must be in (0, 1]"),
    ("levels: [6]", "levels: [6], step: 1.5", "env.wind_force_adaptive.step: must be in (0, 1]"),
    ("levels: [6]", "levels: [6], raise_at: 0.1, lower_at: 0.2", "env.wind_force_adaptive.raise_at: needs 0 <= lower_at < raise_at <= 1"),
    ("levels: [6]", "levels: [6], episodes: 0", "env.wind_force_adaptive.episodes: must be >= 1"),
    ("levels: [6]", "levels: [6], every: 3", "env.wind_force_adaptive.every: unknown field"),
    ("levels: [6]", "levels: [6], judge: stood", "env.wind_force_adaptive.judge: expected one of"),
    ("test_episodes: 1", "test_episodes: 0", "env.wind_force_adaptive.judge: tests judges each level"),
    ("episode_wind_levels: [0, 6]}", "episode_wind_levels: [0, 6], level_force_scales: [1]}",
     "env.settings.level_force_scales: wind_force_adaptive sets"),
    ("select: test", "select: return", "env.wind_force_adaptive: needs checkpoint.select: test"),
])
def test_a_bad_wind_force_adaptive_is_a_one_line_error(tmp_path, old, new, words):
    base = BASE.replace("{levels: [6]}", "{levels: [6], judge: tests}") if "test_episodes" in old else BASE
    assert old in base
    (tmp_path / "f.yaml").write_text(base.replace(old, new))
    with pytest.raises(ExperimentError, match=re.escape(words)):
        load_experiment(str(tmp_path / "f.yaml"))


def test_the_trial_spec_carries_the_rule_with_its_defaults(tmp_path):
    (tmp_path / "f.yaml").write_text(BASE)
    (trial,) = load_experiment(str(tmp_path / "f.yaml")).trials()
    spec = trial.spec()
    assert spec.env.wind_force_adaptive == ForceAdaptiveSpec(
        levels=[6], start=0.5, step=0.05, raise_at=0.3, lower_at=0.1, episodes=20, judge="walked")
    # ... and it survives the trip through Tune's and the checkpoints' plain data
    assert type(spec).from_dict(spec.to_dict()).env.wind_force_adaptive == spec.env.wind_force_adaptive


@pytest.mark.slow
def test_a_trial_grows_the_force_of_a_level_it_survives_and_resumes_with_it(tmp_path):
    """Episodes of 0.25 s end at the time limit before the wind can blow a tiny net over:
    judged by survival, each judgement of level 6 passes, so its scale climbs 0.25 -> 1 a
    step at a time, the env runners blow it (the force per unit of scale stays level 6's), and the
    tests blow the full force all along. A --resume goes on with the checkpoint's scale."""
    (tmp_path / "f.yaml").write_text(BASE.replace(
        "settings: {episode_wind_levels: [0, 6]}",
        "settings: {episode_wind_levels: [6], episode_duration_s: 0.25}").replace(
        "{levels: [6]}", "{levels: [6], start: 0.25, step: 0.25, episodes: 4, lower_at: 0.0, judge: survived}"))
    out, run, history = _train(tmp_path, "force")
    scale, force = history("train/wind_force_scale/level6"), history("env/wind_force_n")
    assert scale[0] == 0.25 and scale[-1] == 1.0 and sorted(scale) == scale, scale
    per_scale = [f / s for f, s in zip(force, scale)]
    assert min(per_scale) > 0.5 and max(per_scale) < 1.0, per_scale  # level 6: about 0.7 N
    assert "training wind force now level 6 x0.25 (from env step 0)" in out.stdout
    assert "training wind force now level 6 x0.50" in out.stdout
    assert run.data.params["spec.env.wind_force_adaptive.levels"] == "[6]"
    assert run.data.params["spec.env.wind_force_adaptive.start"] == "0.25"
    paths = make_report("force", tracking_uri=f"sqlite:///{tmp_path}/mlflow.db",
                        out_dir=str(tmp_path / "report"), log_to_mlflow=False)
    (draws,) = [p for p in paths if p.endswith("wind_draws.md")]
    assert "(steps / force, %)" in open(draws).read()
    state = json.loads(sorted(tmp_path.glob("runs/**/checkpoint_*/" + STATE_FILE))[-1].read_text())
    assert state["adaptive_force"]["scales"] == {"6": 1.0}
    # Resumed from a checkpoint whose record is planted at 0.5 with a count under way.
    for path in tmp_path.glob("runs/**/checkpoint_*/" + STATE_FILE):
        state = json.loads(path.read_text())
        state["adaptive_force"] = {"scales": {"6": 0.5}, "counts": {"6": [3, 3]}}
        path.write_text(json.dumps(state))
    out = gustwind("train", "f.yaml", "--local", "--resume", "--set", "budget.env_steps=700",
                   cwd=tmp_path)
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-3000:]
    assert history("train/wind_force_scale/level6")[len(scale)] == 0.5


@pytest.mark.slow
def test_judged_by_walking_a_level_it_only_stands_in_keeps_its_start(tmp_path):
    """The same 0.25 s episodes survive and walk nowhere: judged by walking (the default)
    level 6 never passes, so its scale stays at the start where survival raised it."""
    (tmp_path / "f.yaml").write_text(BASE.replace(
        "settings: {episode_wind_levels: [0, 6]}",
        "settings: {episode_wind_levels: [6], episode_duration_s: 0.25}").replace(
        "{levels: [6]}", "{levels: [6], start: 0.25, step: 0.25, episodes: 4}"))
    _, run, history = _train(tmp_path, "force", "--set", "budget.env_steps=400")
    scale = history("train/wind_force_scale/level6")
    assert len(scale) == 4 and set(scale) == {0.25}
    assert run.data.metrics["env/fall_rate"] < 1.0  # it survived some: survival would pass them


WALKER = pathlib.Path(__file__).parents[2] / "docs/results/policies/crossq_head_wind_from_walker_seed0_61k.pt"


@pytest.mark.slow
def test_judged_by_tests_a_walker_is_raised_where_it_walks_and_lowered_where_it_falls(tmp_path):
    """The committed head-wind walker (nets and all), not learning (its warm-up outlasts the
    run), judged at level 5 head-on by its edge test, seed 20000: it walks at half the
    force, falls at 75 % and walks again at half, so the scale goes 0.5 -> 0.75 -> 0.5 ->
    0.75, the training episodes blowing each scale the test before chose; the checkpoint
    tests blow the full force, where it walks. (An iteration is longer than an episode: the
    tracked step is the episode count.)"""
    (tmp_path / "f.yaml").write_text(f"""
name: edge
env: {{wind_levels: [5], settings: {{wind_direction_rad: 3.1416, episode_wind_levels: [5]}},
      wind_force_adaptive: {{levels: [5], start: 0.5, step: 0.25, judge: tests}}}}
algorithms:
  - name: crossq
    init: {WALKER}
    settings: {{critic_hiddens: [128, 128], actor_hiddens: [256, 256], train_batch_size: 32,
               num_steps_sampled_before_learning_starts: 100000, policy_average_tau: 0.001}}
seeds: [0]
budget: {{env_steps: 2000, iteration_env_steps: 500}}
checkpoint: {{every_iterations: 1, select: test, test_episodes: 1}}
evaluation: {{episodes: 0, video: false}}
resources: {{local_num_cpus: 1}}
""")
    _, run, history = _train(tmp_path, "edge")
    assert history("force_edge_test/level5/force_scale") == [0.5, 0.75, 0.5, 0.75]
    assert history("force_edge_test/level5/walking_rate") == [1.0, 0.0, 1.0, 0.0]
    assert history("train/wind_force_scale/level5") == [0.5, 0.75, 0.5, 0.75]
    assert set(history("checkpoint_test/walking_rate")) == {1.0}  # the full force
    assert run.data.params["spec.env.wind_force_adaptive.judge"] == "tests"
