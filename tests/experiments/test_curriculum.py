"""env.wind_curriculum: the training wind grows with a trial's env steps (issue 13 item 4)."""
import re

import pytest
from mlflow.tracking import MlflowClient

from gw_exp_helpers import gustwind
from gustrun.schema import ExperimentError, TrialSpec, curriculum_level, load_experiment
from gustwind import info_keys as K
from gustwind.env import GustyBipedEnv

BASE = """
name: curriculum
env: {{wind_levels: {levels}, wind_curriculum: {stages}}}
algorithms:
  - name: ddpg
    variants: [D]
    settings: {{actor_hiddens: [16, 16], critic_hiddens: [16, 16], train_batch_size: 16,
               num_steps_sampled_before_learning_starts: 32, updates_per_step: 0.1,
               rollout_fragment_length: 25}}
seeds: [0]
budget: {{env_steps: 400, iteration_env_steps: 100}}
checkpoint: {{every_iterations: 2}}
evaluation: {{episodes: 0, video: false}}
resources: {{local_num_cpus: 1}}
"""


def _load(tmp_path, levels="[3]", stages="[[0, 3], [200, 5]]"):
    path = tmp_path / "c.yaml"
    path.write_text(BASE.format(levels=levels, stages=stages))
    return load_experiment(str(path))


def test_the_level_is_the_last_stage_reached():
    stages = [[0, 3], [100, 4], [250, 6]]
    assert [curriculum_level(stages, n) for n in (0, 99, 100, 249, 250, 10**6)] == [3, 3, 4, 4, 6, 6]
    assert curriculum_level(None, 500) is None
    # a curriculum of level sets: the list the episodes draw from
    sets = [[0, [0, 1, 2, 3]], [100, [0, 1, 2, 3, 4, 5, 6]]]
    assert curriculum_level(sets, 99) == [0, 1, 2, 3]
    assert curriculum_level(sets, 100) == [0, 1, 2, 3, 4, 5, 6]


@pytest.mark.parametrize("levels, stages, words", [
    ("[3]", "[[10, 3], [200, 5]]", "env.wind_curriculum[0]: the first stage starts at 0"),
    ("[3]", "[[0, 3], [200, 5], [200, 6]]", "env.wind_curriculum[2]: env_steps must grow"),
    ("[3]", "[[0, 3], [200, 13]]", "env.wind_curriculum[1]: the level must be a Beaufort level 0..12"),
    ("[3]", "[[0, 3], [200]]", "env.wind_curriculum[1]: expected [env_steps, level]"),
    ("[3]", "[]", "env.wind_curriculum: give at least one"),
    ("[3, 4]", "[[0, 3], [200, 5]]", "env.wind_levels: with a wind_curriculum, the one level it starts at: [3]"),
    ("[3]", "[[0, [0, 3]], [200, 5]]", "env.wind_curriculum: give every stage's level as a list"),
    ("[3]", "[[0, [0, 3]], [200, [0, 13]]]", "env.wind_curriculum[1]: each level of the list must be a Beaufort level 0..12"),
    ("[3]", "[[0, []], [200, [5]]]", "env.wind_curriculum[0]: a stage's list needs at least one level"),
    ("[3]", "[[0, [0, 3]], [200, [0, 1.5]]]", "env.wind_curriculum[1]: each level of the list must be an integer"),
    ("[3, 4]", "[[0, [0, 3]], [200, [6]]]", "env.wind_levels: with a wind_curriculum, one level (it names the trial)"),
])
def test_a_bad_curriculum_is_a_one_line_error(tmp_path, levels, stages, words):
    with pytest.raises(ExperimentError, match=re.escape(words)):
        _load(tmp_path, levels, stages)


def test_the_trial_spec_carries_the_curriculum(tmp_path):
    (trial,) = _load(tmp_path).trials()
    spec = trial.spec()
    assert spec.env.wind_curriculum == [[0, 3], [200, 5]]
    assert spec.wind_level == 3 and spec.test_level == 5
    assert TrialSpec.from_dict(spec.to_dict()) == spec


def test_a_curriculum_of_level_sets_starts_with_its_first_list_and_tests_its_last(tmp_path):
    (trial,) = _load(tmp_path, "[3]", "[[0, [0, 1, 2, 3]], [200, [0, 2, 4, 4, 6]]]").trials()
    spec = trial.spec()
    # the env is built drawing from the first stage's levels; the trial sets the later ones
    assert spec.env.settings["episode_wind_levels"] == [0, 1, 2, 3]
    # checkpoint tests at every level of the last stage; the test level names the trial
    assert spec.checkpoint_test_levels == [0, 2, 4, 6]
    assert spec.test_level == 3
    assert TrialSpec.from_dict(spec.to_dict()) == spec


def test_a_curriculum_of_level_sets_replaces_episode_wind_levels(tmp_path):
    path = tmp_path / "c.yaml"
    path.write_text(BASE.format(levels="[3]", stages="[[0, [0, 3]], [200, [6]]]").replace(
        "wind_curriculum:", "settings: {episode_wind_levels: [0, 6]}, wind_curriculum:"))
    with pytest.raises(ExperimentError, match=re.escape(
            "env.settings.episode_wind_levels: a wind_curriculum of level lists gives")):
        load_experiment(str(path))


def test_the_env_draws_from_new_levels_at_the_next_reset():
    env = GustyBipedEnv(wind_level=3, episode_wind_levels=[0])
    try:
        _, info = env.reset(seed=0)
        assert info[K.WIND_LEVEL] == 0
        env.set_episode_wind_levels([5, 6])
        *_, info = env.step(env.action_space.sample() * 0)
        assert info[K.WIND_LEVEL] == 0  # the episode under way keeps its wind
        drawn = {env.reset(seed=seed)[1][K.WIND_LEVEL] for seed in range(12)}
        assert drawn == {5, 6}
        assert env.config.wind.episode_wind_levels == (5, 6)
        for bad, words in (([], "at least one Beaufort level"), ([3, 13], "Beaufort level 0..12"),
                           (4, "a list of Beaufort levels")):
            with pytest.raises(ValueError, match=re.escape(words)):
                env.set_episode_wind_levels(bad)
        assert env.config.wind.episode_wind_levels == (5, 6)
    finally:
        env.close()


def test_the_env_takes_a_new_level_at_the_next_reset():
    env = GustyBipedEnv(wind_level=3)
    try:
        _, info = env.reset(seed=0)
        env.set_wind_level(6)
        *_, info = env.step(env.action_space.sample() * 0)
        assert info[K.WIND_LEVEL] == 3  # the episode under way keeps its wind
        _, info = env.reset(seed=0)
        assert info[K.WIND_LEVEL] == 6
        # One home, one writer: the config says the level new episodes blow at.
        assert env.config.wind_level == env.wind_level == 6
        with pytest.raises(AttributeError):
            env.wind_level = 4
        with pytest.raises(ValueError, match="set_wind_level must be a Beaufort level"):
            env.set_wind_level(13)
        assert env.config.wind_level == 6
    finally:
        env.close()


@pytest.mark.slow
def test_a_trial_follows_its_curriculum(tmp_path):
    (tmp_path / "c.yaml").write_text(BASE.format(levels="[3]", stages="[[0, 3], [200, 5]]"))
    out = gustwind("train", "c.yaml", "--local", cwd=tmp_path)
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-3000:]
    logged = out.stdout + out.stderr
    # said once per change by the driver's progress display, not by the trial's process
    assert "[ddpg-D_wind3_seed0] training wind now level 3 (from env step 0)\n" in out.stdout
    assert re.search(r"^\[ddpg-D_wind3_seed0\] training wind now level 5 \(from env step 2\d\d\)$",
                     out.stdout, re.M)
    assert logged.count("training wind now") == 2 and "pid=" not in logged
    client = MlflowClient(f"sqlite:///{tmp_path}/mlflow.db")
    exp = client.get_experiment_by_name("curriculum")
    (run,) = client.search_runs([exp.experiment_id], filter_string="tags.role = 'trial'")
    history = client.get_metric_history(run.info.run_id, "train/wind_level")
    levels = [m.value for m in sorted(history, key=lambda m: m.step)]
    assert levels[0] == 3 and levels[-1] == 5 and sorted(levels) == levels
    # and the episodes felt it: the wind force goes as the square of the wind speed (level 5
    # blows at about twice level 3's speed)
    force = [m.value for m in sorted(client.get_metric_history(run.info.run_id, "env/wind_force_n"),
                                     key=lambda m: m.step)]
    assert force[-1] > 2 * force[0], force
    # The checkpoints Tune kept (the best and the latest) were trained at the last stage's
    # wind: under a curriculum the best is ranked within the last stage (CHECKPOINT_SCORE).
    import json
    kept = list(tmp_path.glob("runs/curriculum/*/ddpg-D_*/checkpoint_*/gustrun_trial.json"))
    assert kept
    for state in kept:
        assert json.loads(state.read_text())["env_steps"] >= 200, state


@pytest.mark.slow
def test_a_trial_follows_a_curriculum_of_level_sets(tmp_path):
    """Calm air drawn first (the wind force exactly 0), then levels 5 and 6 drawn per episode:
    the list reaches the env runners' envs, and the checkpoints test the last list's levels."""
    (tmp_path / "c.yaml").write_text(
        BASE.format(levels="[3]", stages="[[0, [0]], [200, [5, 6]]]")
        .replace("checkpoint: {every_iterations: 2}",
                 "checkpoint: {every_iterations: 2, select: test, test_episodes: 1}"))
    out = gustwind("train", "c.yaml", "--local", cwd=tmp_path)
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-3000:]
    logged = out.stdout + out.stderr
    assert "[ddpg-D_wind3_seed0] training wind now levels 0 drawn per episode (from env step 0)" in logged
    assert re.search(r"^\[ddpg-D_wind3_seed0\] training wind now levels 5, 6 drawn per episode "
                     r"\(from env step 2\d\d\)$", logged, re.M)
    client = MlflowClient(f"sqlite:///{tmp_path}/mlflow.db")
    exp = client.get_experiment_by_name("curriculum")
    (run,) = client.search_runs([exp.experiment_id], filter_string="tags.role = 'trial'")

    def history(key):
        return [m.value for m in sorted(client.get_metric_history(run.info.run_id, key),
                                        key=lambda m: m.step)]

    levels = history("train/wind_level")  # a list stage logs its strongest level
    assert levels[0] == 0.0 and levels[-1] == 6.0 and set(levels) == {0.0, 6.0}, levels
    force = history("env/wind_force_n")
    assert force[0] == 0.0 and force[-1] > 0.3, force  # level 5 pushes 0.44 N, 6 0.71 N
    assert set(run.data.metrics) >= {"checkpoint_test/level5/walking_rate",
                                     "checkpoint_test/level6/walking_rate"}
    assert not any(k.startswith("checkpoint_test/level0/") for k in run.data.metrics)
    # the report shows each test at each level (one episode a level here)
    out = gustwind("report", "curriculum", "--no-mlflow", "--out", "rep",
                   "--tracking-uri", f"sqlite:///{tmp_path}/mlflow.db", cwd=tmp_path)
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-3000:]
    by_level = (tmp_path / "rep" / "checkpoint_levels.md").read_text()
    tests = len(history("checkpoint_test/walking_rate"))
    rows = re.findall(r"^\| [\d,]+ \| \d+ \| [01] / [01] / 1 \| [01] / [01] / 1 \| (?:yes)? \|$",
                      by_level, re.M)
    assert "| Level 5 | Level 6 |" in by_level and len(rows) == tests >= 1, by_level


def _trial_at(stages, env_steps, all_returns, stage_returns):
    """A GustTrial's scoring state, without building its algorithm."""
    from collections import deque

    from gustrun.trainable import GustTrial

    trial = GustTrial.__new__(GustTrial)
    # A spec as stored: the fields the score reads, the rest at their defaults.
    trial.spec = TrialSpec.from_dict({
        "experiment": "c", "trial": "t", "method": "ddpg", "algorithm": "ddpg", "variant": "",
        "wind_level": 3, "seed": 0, "env": {"wind_curriculum": stages},
        "algorithm_settings": {}, "budget": {}, "env_runners": {}, "resources": {},
        "checkpoint": {}, "evaluation": {}, "tracking": {}})
    trial.env_steps = env_steps
    trial.returns = deque(all_returns, maxlen=100)
    trial.stage_returns = deque(stage_returns, maxlen=100)
    return trial


def test_a_later_stage_always_ranks_above_an_earlier_one():
    """Level-3 returns of 140 must not keep a level-6 checkpoint returning 60 from being the
    one tested: the stage's own mean counts, less an offset per stage still ahead."""
    stages = [[0, 3], [100, 4], [250, 6]]
    early = _trial_at(stages, 240, [140.0] * 50, [140.0] * 20)._checkpoint_score(4)
    late = _trial_at(stages, 300, [140.0] * 50 + [60.0] * 10, [60.0] * 10)._checkpoint_score(6)
    later = _trial_at(stages, 400, [60.0] * 60, [70.0] * 10)._checkpoint_score(6)
    assert early < late < later
    assert late == 60.0  # the last stage's score is its plain mean return
    assert _trial_at(stages, 300, [140.0], [])._checkpoint_score(6) == float("-inf")
    # Without a curriculum the score is return(100), as before.
    assert _trial_at(None, 300, [10.0, 30.0], [])._checkpoint_score(None) == 20.0


# ----------------------------------------------------------- env.settings_curriculum --
SETTINGS_BASE = BASE.replace("wind_curriculum: {stages}}}", "settings: {{gust_sigma: 0.5}}, "
                             "settings_curriculum: {stages}}}")


def _load_settings(tmp_path, stages):
    path = tmp_path / "s.yaml"
    path.write_text(SETTINGS_BASE.format(levels="[6]", stages=stages))
    return load_experiment(str(path))


def test_the_wind_settings_are_the_last_stage_reached_else_the_files():
    from gustrun.schema import curriculum_settings

    stages = [[0, {"wind_force_scale": 0.6, "gust_sigma": 0.0}], [100, {"wind_force_scale": 0.8}],
              [200, {}]]
    base = {"gust_sigma": 0.5}
    got = [curriculum_settings(stages, n, base) for n in (0, 99, 100, 250)]
    assert got == [{"gust_sigma": 0.0, "wind_force_scale": 0.6}] * 2 + [
        {"gust_sigma": 0.5, "wind_force_scale": 0.8}, {"gust_sigma": 0.5, "wind_force_scale": 1.0}]
    assert curriculum_settings(None, 10, base) is None


def test_the_trial_spec_carries_the_settings_curriculum(tmp_path):
    exp = _load_settings(tmp_path, "[[0, {wind_force_scale: 0.5}], [200, {}]]")
    spec = exp.trials()[0].spec()
    assert spec.env.settings_curriculum == [[0, {"wind_force_scale": 0.5}], [200, {}]]
    assert TrialSpec.from_dict(spec.to_dict()).env.settings_curriculum == spec.env.settings_curriculum
    assert spec.env.settings["gust_sigma"] == 0.5  # the tests' and the evaluation's wind


@pytest.mark.parametrize("stages, words", [
    ("[[10, {gust_sigma: 0.0}]]", "env.settings_curriculum[0]: the first stage starts at 0"),
    ("[[0, {}], [200, {}], [200, {}]]", "env.settings_curriculum[2]: env_steps must grow"),
    ("[[0, {}], [200, 0.5]]", "env.settings_curriculum[1]: expected [env_steps, {setting: value"),
    ("[[0, {max_torque_nm: 1.0}]]", "env.settings_curriculum[0].max_torque_nm: only the wind's settings"),
    ("[[0, {episode_wind_levels: [0, 6]}]]", "env.settings_curriculum[0].episode_wind_levels: only the wind"),
    ("[[0, {wind_force_scale: -0.5}]]", "env.settings_curriculum[0]: wind_force_scale must be a finite number >= 0"),
    ("[[0, {gust_sigma: fast}]]", "env.settings_curriculum[0]: gust_sigma must be a number"),
    ("[]", "env.settings_curriculum: give at least one"),
])
def test_a_bad_settings_curriculum_is_a_one_line_error(tmp_path, stages, words):
    with pytest.raises(ExperimentError, match=re.escape(words)):
        _load_settings(tmp_path, stages)


def test_the_force_scale_scales_the_wind_and_the_env_takes_new_wind_settings_at_reset():
    env = GustyBipedEnv(wind_level=6)
    try:
        env.reset(seed=3)
        full = [env.step(env.action_space.sample() * 0)[4][K.WIND_FORCE_N] for _ in range(5)]
        env.set_wind_settings({"wind_force_scale": 0.5})
        assert env.config.wind.wind_force_scale == 0.5
        env.reset(seed=3)  # the same seed: the same gusts, half the force
        half = [env.step(env.action_space.sample() * 0)[4][K.WIND_FORCE_N] for _ in range(5)]
        assert half == pytest.approx([0.5 * f for f in full], rel=1e-9) and min(half) > 0
        for bad, words in (({"max_torque_nm": 1.0}, "cannot change during training"),
                           ({"wind_force_scale": float("inf")}, "wind_force_scale must be")):
            with pytest.raises(ValueError, match=words):
                env.set_wind_settings(bad)
        assert env.config.wind.wind_force_scale == 0.5  # a refused change changes nothing
    finally:
        env.close()


@pytest.mark.slow
def test_a_trial_follows_its_settings_curriculum(tmp_path):
    """No wind force for the first 200 env steps (wind_force_scale 0), then the file's level-6
    wind: the stages reach the env runners' envs, and the episodes feel it."""
    (tmp_path / "s.yaml").write_text(SETTINGS_BASE.format(
        levels="[6]", stages="[[0, {wind_force_scale: 0.0}], [200, {}]]"))
    out = gustwind("train", "s.yaml", "--local", cwd=tmp_path)
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-3000:]
    client = MlflowClient(f"sqlite:///{tmp_path}/mlflow.db")
    exp = client.get_experiment_by_name("curriculum")
    (run,) = client.search_runs([exp.experiment_id], filter_string="tags.role = 'trial'")
    force = [m.value for m in sorted(client.get_metric_history(run.info.run_id, "env/wind_force_n"),
                                     key=lambda m: m.step)]
    assert force[0] == 0.0 and force[-1] > 0.5, force  # level 6: about 0.7 N
    assert run.data.params["spec.env.settings_curriculum"].startswith("[[0, {")
    scale = [m.value for m in sorted(client.get_metric_history(
        run.info.run_id, "train/wind_setting/wind_force_scale"), key=lambda m: m.step)]
    assert scale[0] == 0.0 and scale[-1] == 1.0 and sorted(scale) == scale, scale
    # said once per change by the driver's progress display
    assert "training wind settings now wind_force_scale=0.0 (from env step 0)" in out.stdout
    assert re.search(r"training wind settings now wind_force_scale=1\.0 \(from env step 2\d\d\)",
                     out.stdout), out.stdout[-2000:]
