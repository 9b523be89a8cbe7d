"""Experiment files: malformed ones are rejected naming file and field; grids expand right."""
import dataclasses
import pathlib
import re
import subprocess
import sys
import textwrap

import pytest

from gustrun.schema import DDPG_VARIANTS, ExperimentError, load_experiment
from gustrun.schema.spec import as_file_data

ROOT = pathlib.Path(__file__).resolve().parents[2]
GOOD = """
name: t
env: {wind_levels: [3, 4], reward: reshaped}
algorithms:
  - {name: ddpg, variants: [A, D], settings: {actor_hiddens: [8, 8]}}
  - {name: sac, reward: standard}
seeds: [0, 1, 2]
budget: {episodes: 5}
"""


def write(tmp_path, text, name="exp.yaml"):
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return str(path)


def test_good_file_expands_methods_x_levels_x_seeds(tmp_path):
    exp = load_experiment(write(tmp_path, GOOD))
    trials = exp.trials()
    assert len(trials) == 3 * 2 * 3
    names = {t.name for t in trials}
    assert "ddpg-A_wind3_seed0" in names and "sac_wind4_seed2" in names
    assert len(names) == len(trials)


def test_variants_are_reward_plus_ddpg_switches(tmp_path):
    exp = load_experiment(write(tmp_path, GOOD))
    by_label = {m.label: m for m in exp.methods()}
    for v in ("A", "D"):
        m = by_label[f"ddpg-{v}"]
        assert m.reward == DDPG_VARIANTS[v]["reward"]
        assert m.settings["her"] is DDPG_VARIANTS[v]["her"]
        assert m.settings["adaptive_exploration"] is DDPG_VARIANTS[v]["adaptive_exploration"]
        assert m.settings["actor_hiddens"] == [8, 8]
    assert by_label["sac"].reward == "standard"
    spec = next(t for t in exp.trials() if t.name == "ddpg-D_wind4_seed1").spec()
    assert spec.wind_level == 4 and spec.seed == 1 and spec.variant == "D"
    assert spec.env.reward == "reshaped"
    with pytest.raises(dataclasses.FrozenInstanceError):
        spec.seed = 2  # typed and frozen from the schema to the trainable


def test_scaling_and_fault_tolerance_settings_reach_the_rllib_config(tmp_path):
    """Runners, learners, GPUs and runner restarts come from the YAML, per algorithm too."""
    from gustrun.rllib_config import build_rllib_config

    text = GOOD.replace("{name: sac, reward: standard}",
                        "{name: sac, reward: standard, resources: {num_gpus_per_learner: 0.5}}")
    text += textwrap.dedent("""
        env_runners: {num_env_runners: 3, num_envs_per_env_runner: 2, ignore_env_runner_failures: true}
        resources: {num_learners: 1, num_cpus_per_learner: 2}
        """)
    exp = load_experiment(write(tmp_path, text))
    ddpg = next(t for t in exp.trials() if t.method.label == "ddpg-A")
    sac = next(t for t in exp.trials() if t.method.label == "sac")
    config = build_rllib_config(ddpg.spec())
    assert (config.num_env_runners, config.num_envs_per_env_runner) == (3, 2)
    assert config.ignore_env_runner_failures is True and config.restart_failed_env_runners is True
    assert (config.num_learners, config.num_cpus_per_learner, config.num_gpus_per_learner) == (1, 2, 0)
    sac_config = build_rllib_config(sac.spec())
    assert (sac_config.num_learners, sac_config.num_gpus_per_learner) == (1, 0.5)


def test_paper_grid_is_the_papers():
    exp = load_experiment(str(ROOT / "experiments" / "paper.yaml"))
    labels = [m.label for m in exp.methods()]
    assert labels == ["ddpg-A", "ddpg-B", "ddpg-C", "ddpg-D", "sac", "a3c"]
    assert exp.env.wind_levels == [3, 4, 5, 6]
    assert exp.budget.episodes == 5000
    assert len(exp.seeds) >= 3
    assert len(exp.trials()) == 6 * 4 * len(exp.seeds)


def test_smoke_block_shrinks_the_grid_and_the_command_line_wins():
    paper = str(ROOT / "experiments" / "paper.yaml")
    exp = load_experiment(paper, smoke=True)
    assert exp.budget.episodes < 50
    assert len(exp.trials()) == 6
    # --set and --seed apply after the smoke block, so they are not undone by it
    exp = load_experiment(paper, smoke=True, seeds=[4, 5], overrides=("budget.episodes=7",))
    assert exp.seeds == [4, 5] and exp.budget.episodes == 7
    assert len(exp.trials()) == 12
    # without --smoke the block is validated but not applied
    assert load_experiment(paper).budget.episodes == 5000


def test_old_local_block_is_a_rename_error(tmp_path):
    path = tmp_path / "old.yaml"
    path.write_text(GOOD + "local: {seeds: [0]}\n")
    with pytest.raises(ExperimentError) as e:
        load_experiment(str(path), check_settings=False)
    message = str(e.value)
    assert "\n" not in message and "local:" in message and "smoke:" in message and "rename" in message


def test_smoke_covers_every_algorithm():
    exp = load_experiment(str(ROOT / "experiments" / "smoke.yaml"))
    assert sorted({m.algorithm for m in exp.methods()}) == ["a3c", "ddpg", "sac"]


BAD = [
    # (what, yaml, field named in the error, words the error must contain)
    ("unknown top-level key", GOOD + "learning_rate: 3\n", "learning_rate", "unknown field"),
    ("unknown nested key", GOOD.replace("budget: {episodes: 5}", "budget: {episodes: 5, epochs: 2}"),
     "budget.epochs", "unknown field"),
    ("wrong type", GOOD.replace("episodes: 5", "episodes: five"), "budget.episodes", "integer"),
    ("wrong list item type", GOOD.replace("seeds: [0, 1, 2]", "seeds: [0, x]"), "seeds[1]", "integer"),
    ("unknown algorithm", GOOD.replace("name: sac", "name: td3"), "algorithms[1].name", "'sac'"),
    ("unknown wind level", GOOD.replace("[3, 4]", "[3, 13]"), "env.wind_levels[1]", "0..12"),
    ("unknown reward", GOOD.replace("reward: reshaped", "reward: shaped"), "env.reward", "'standard'"),
    ("empty seeds", GOOD.replace("seeds: [0, 1, 2]", "seeds: []"), "seeds", "empty grid"),
    ("empty wind levels", GOOD.replace("[3, 4]", "[]"), "env.wind_levels", "empty grid"),
    ("empty algorithms", GOOD.split("algorithms:")[0] + "algorithms: []\nseeds: [0]\nbudget: {episodes: 5}\n",
     "algorithms", "empty grid"),
    ("empty variants", GOOD.replace("variants: [A, D]", "variants: []"), "algorithms[0].variants", "empty grid"),
    ("unknown variant", GOOD.replace("[A, D]", "[A, E]"), "algorithms[0].variants[1]", "'A'"),
    ("variant on sac", GOOD.replace("{name: sac, reward: standard}", "{name: sac, variants: [A]}"),
     "algorithms[1].variants", "only"),
    ("no budget", GOOD.replace("budget: {episodes: 5}", "budget: {}"), "budget", "exactly one"),
    ("two budgets", GOOD.replace("{episodes: 5}", "{episodes: 5, env_steps: 9}"), "budget", "exactly one"),
    ("unknown algorithm setting", GOOD.replace("actor_hiddens: [8, 8]", "actor_hiden: [8]"),
     "algorithms[0].settings", "actor_hiden"),
    ("unknown env setting", GOOD.replace("reward: reshaped}", "reward: reshaped, settings: {max_torque: 1}}"),
     "env.settings", "max_torque"),
    ("unknown per-algorithm resource", GOOD.replace("{name: sac, reward: standard}",
                                                    "{name: sac, reward: standard, resources: {gpus: 1}}"),
     "algorithms[1].resources.gpus", "num_gpus_per_learner"),
    ("negative learners", GOOD + "resources: {num_learners: -1}\n", "resources.num_learners", ">= 0"),
    ("unknown evaluation level", GOOD + "evaluation: {wind_levels: [3, 14]}\n",
     "evaluation.wind_levels[1]", "0..12"),
    ("empty evaluation levels", GOOD + "evaluation: {wind_levels: []}\n", "evaluation.wind_levels",
     "non-empty"),
    ("unknown checkpoint selection", GOOD + "checkpoint: {select: walking}\n", "checkpoint.select",
     "'return' or 'test'"),
    ("test selection without periodic checkpoints",
     GOOD + "checkpoint: {select: test, every_iterations: 0}\n", "checkpoint.select",
     "every_iterations >= 1"),
    ("no test episodes", GOOD + "checkpoint: {select: test, test_episodes: 0}\n",
     "checkpoint.test_episodes", ">= 1"),
    ("test stop share above 1", GOOD + "checkpoint: {test_stop_below: 8}\n",
     "checkpoint.test_stop_below", "(0, 1]"),
    ("test stop share of 0", GOOD + "checkpoint: {test_stop_below: 0}\n",
     "checkpoint.test_stop_below", "(0, 1]"),
    ("unknown test direction", GOOD + "checkpoint: {test_wind_directions: [head, north]}\n",
     "checkpoint.test_wind_directions[1]", "one of to_left, to_right, head, tail, wandering"),
    ("empty test directions", GOOD + "checkpoint: {test_wind_directions: []}\n",
     "checkpoint.test_wind_directions", "non-empty list"),
    ("a test direction twice", GOOD + "checkpoint: {test_wind_directions: [head, head]}\n",
     "checkpoint.test_wind_directions", "twice"),
    ("test every 0 iterations", GOOD + "checkpoint: {test_every_iterations: 0}\n",
     "checkpoint.test_every_iterations", ">= 1"),
    ("no test workers", GOOD + "checkpoint: {test_workers: 0}\n",
     "checkpoint.test_workers", ">= 1"),
    ("test every half iteration", GOOD + "checkpoint: {test_every_iterations: 0.5}\n",
     "checkpoint.test_every_iterations", ""),
    ("not a mapping", "- 1\n- 2\n", "", "must be a mapping"),
    ("broken YAML", "name: [unclosed\n", "line", "not valid YAML"),
]


@pytest.mark.parametrize("what,text,field,words", BAD, ids=[b[0] for b in BAD])
def test_malformed_file_is_rejected_naming_file_and_field(tmp_path, what, text, field, words):
    path = write(tmp_path, text, name="bad.yaml")
    with pytest.raises(ExperimentError) as info:
        load_experiment(path)
    message = str(info.value)
    assert "bad.yaml" in message
    assert f": {field}" in message or field in message.split(":")[1]
    assert words in message
    assert "\n" not in message


def test_cli_check_reports_one_line_and_exit_2(tmp_path):
    path = write(tmp_path, GOOD.replace("[3, 4]", "[3, 99]"), name="bad.yaml")
    out = subprocess.run([sys.executable, "-m", "gustrun.cli", "check", path],
                         capture_output=True, text=True, cwd=tmp_path)
    assert out.returncode == 2
    lines = [ln for ln in out.stderr.splitlines() if ln.startswith("gustwind: error:")]
    assert len(lines) == 1 and "env.wind_levels[1]" in lines[0]


def test_cli_check_lists_trials(tmp_path):
    out = subprocess.run([sys.executable, "-m", "gustrun.cli", "check", write(tmp_path, GOOD)],
                         capture_output=True, text=True, cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    assert "ok, 18 trials" in out.stdout


def test_docs_list_every_field_of_the_file_format():
    import dataclasses

    from gustrun import schema as S
    from gustrun.schema.spec import LOADER_FIELDS

    text = (ROOT / "docs" / "experiments.md").read_text()
    for cls in (S.Experiment, S.EnvSpec, S.ForceAdaptiveSpec, S.AlgorithmSpec, S.BudgetSpec, S.EnvRunnersSpec,
                S.ResourcesSpec, S.CheckpointSpec, S.EvaluationSpec, S.TrackingSpec):
        for f in dataclasses.fields(cls):
            if f.name not in LOADER_FIELDS and not dataclasses.is_dataclass(f.type if not isinstance(f.type, str) else None):
                if f.name in ("env", "budget", "env_runners", "resources", "checkpoint", "evaluation", "tracking"):
                    continue  # the groups themselves
                assert f"`{f.name}`" in text, f"{cls.__name__}.{f.name} missing from docs/experiments.md"


def test_a_spec_stored_before_newer_fields_existed_still_builds(tmp_path):
    """--resume reads the trial spec Tune stored; fields added since then take their defaults."""
    from gustrun.rllib_config import build_rllib_config

    from gustrun.schema import TrialSpec

    stored = load_experiment(write(tmp_path, GOOD)).trials()[0].spec().to_dict()
    for key in ("restart_failed_env_runners", "max_num_env_runner_restarts", "ignore_env_runner_failures"):
        del stored["env_runners"][key]
    stored["resources"] = {"num_cpus_for_main_process": 0.5}
    for key in ("select", "test_episodes"):
        del stored["checkpoint"][key]
    del stored["env"]["wind_curriculum"]
    stored["a_field_since_removed"] = 1
    spec = TrialSpec.from_dict(stored)
    # Stored before checkpoint.select existed: as it ran then, by return and untested.
    assert spec.checkpoint.select == "return" and spec.checkpoint.test_episodes == 0
    assert spec.env.wind_curriculum is None
    config = build_rllib_config(spec)
    assert config.restart_failed_env_runners is True and config.num_learners == 0
    assert config.num_cpus_for_main_process == 0.5


def test_check_lists_every_error_of_a_file_one_line_each(tmp_path):
    text = GOOD.replace("budget: {episodes: 5}", "budgte: {episodes: 5}").replace("[3, 4]", "[3, 99]")
    path = write(tmp_path, text, name="bad.yaml")
    with pytest.raises(ExperimentError) as info:
        load_experiment(path)
    lines = str(info.value).splitlines()
    assert lines[0].endswith("errors:")
    assert any("budgte: unknown field; did you mean 'budget'?" in ln for ln in lines)
    assert any("env.wind_levels[1]" in ln and "0..12" in ln for ln in lines)


@pytest.mark.parametrize("settings,field,words", [
    ("{gamma: 1.5}", "gamma", "expected a number in [0.0, 1.0], got 1.5"),
    ("{train_batch_size: '64'}", "train_batch_size", "expected an integer > 0, got '64'"),
    ("{actor_hiddens: '400,300'}", "actor_hiddens",
     "expected a non-empty list of positive ints, e.g. [400, 300], got '400,300'"),
    ("{ou_sigma: -0.1}", "ou_sigma", "expected a number >= 0, got -0.1"),
    ("{her_windw: 3}", "her_windw", "unknown setting; did you mean 'her_window'?"),
])
def test_check_runs_the_algorithm_validation_train_would(tmp_path, settings, field, words):
    text = ("algorithms:\n  - name: ddpg\n    settings: " + settings + "\nbudget: {env_steps: 100}\n")
    with pytest.raises(ExperimentError, match=re.escape(
            f"bad.yaml: algorithms[0].settings.{field}: {words}")):
        load_experiment(write(tmp_path, text, name="bad.yaml"))


def test_async_sampling_is_checked_against_the_methods_env_runners(tmp_path):
    text = ("algorithms:\n  - name: ddpg\n    settings: {async_sampling: true}\n"
            "budget: {env_steps: 100}\n")
    with pytest.raises(ExperimentError, match=r"algorithms\[0\].settings.async_sampling: needs at "
                                              r"least one remote env runner.*num_env_runners: 1"):
        load_experiment(write(tmp_path, text, name="bad.yaml"))
    ok = text + "env_runners: {num_env_runners: 1}\n"
    exp = load_experiment(write(tmp_path, ok, name="ok.yaml"))
    assert exp.algorithms[0].settings["async_sampling"] is True


def test_numbers_in_e_notation_are_numbers_duplicates_and_empty_files_are_errors(tmp_path):
    text = "algorithms:\n  - name: ddpg\n    settings: {actor_lr: 1e-3, replay_buffer_capacity: 100000}\nbudget: {env_steps: 100}\n"
    exp = load_experiment(write(tmp_path, text, name="ok.yaml"))
    assert exp.algorithms[0].settings["actor_lr"] == 1e-3
    dup = text + "budget: {env_steps: 200}\n"
    with pytest.raises(ExperimentError, match=r"line 5: .*duplicate key 'budget'"):
        load_experiment(write(tmp_path, dup, name="dup.yaml"))
    with pytest.raises(ExperimentError, match="the file is empty"):
        load_experiment(write(tmp_path, "", name="empty.yaml"))


def test_a_merged_anchor_may_be_overridden_but_a_key_written_twice_may_not(tmp_path):
    text = ("algorithms:\n"
            "  - {name: ddpg, label: base, settings: &recipe {gamma: 0.98, actor_lr: 7.0e-4}}\n"
            "  - {name: ddpg, label: gamma, settings: {<<: *recipe, gamma: 0.99}}\n"
            "budget: {env_steps: 100}\n")
    exp = load_experiment(write(tmp_path, text, name="ok.yaml"))
    assert [a.settings for a in exp.algorithms] == [{"gamma": 0.98, "actor_lr": 7.0e-4},
                                                    {"gamma": 0.99, "actor_lr": 7.0e-4}]
    twice = text.replace("gamma: 0.99}", "gamma: 0.99, gamma: 0.9}")
    with pytest.raises(ExperimentError, match=r"line 3: .*duplicate key 'gamma'"):
        load_experiment(write(tmp_path, twice, name="twice.yaml"))


def test_command_line_overrides_are_typed_by_the_schema_and_filter_the_grid(tmp_path):
    path = write(tmp_path, GOOD)
    exp = load_experiment(path, overrides=("algorithms[0].settings.ou_sigma=0.03",
                                           "env.settings.max_torque_nm=3.0"),
                          seeds=[7, 8], only=("method=ddpg-D", "level=4"))
    assert [t.name for t in exp.trials()] == ["ddpg-D_wind4_seed7", "ddpg-D_wind4_seed8"]
    assert exp.algorithms[0].settings["ou_sigma"] == 0.03
    assert exp.env.settings["max_torque_nm"] == 3.0
    with pytest.raises(ExperimentError, match=r"budget.episodes: expected an integer"):
        load_experiment(path, overrides=("budget.episodes=many",))
    with pytest.raises(ExperimentError, match=r"--set algorithms\[5\]"):
        load_experiment(path, overrides=("algorithms[5].name=ddpg",))
    with pytest.raises(ExperimentError, match=r"--only method: \['td3'\] not in"):
        load_experiment(path, only=("method=td3",))
    with pytest.raises(ExperimentError, match="gamma"):  # overrides go through validate() too
        load_experiment(path, overrides=("algorithms[0].settings.gamma=2",))


def test_trials_record_their_profile_and_old_specs_read_as_geared(tmp_path):
    from gustwind.config import LEGACY_PROFILE, make_config, stored_env_settings

    path = tmp_path / "exp.yaml"
    path.write_text(GOOD)
    from gustrun.schema import TrialEnvSpec

    spec = load_experiment(str(path)).trials()[0].spec()
    assert spec.env.settings["profile"] == make_config().profile == "mathworks"
    assert stored_env_settings(spec.to_dict())["profile"] == "mathworks"
    assert TrialEnvSpec.of_stored({"env": {"settings": {"max_torque_nm": 3.0}}}).env_kwargs() == {
        "max_torque_nm": 3.0, "profile": "geared", "reward": "reshaped"}
    # A spec (or exported policy) written before the profile was recorded was geared's.
    old = {"env": {"reward": "reshaped", "settings": {"max_torque_nm": 3.0}}}
    assert LEGACY_PROFILE == "geared"
    assert stored_env_settings(old) == {"max_torque_nm": 3.0, "profile": "geared"}
    assert stored_env_settings({}) == {"profile": "geared"}


def test_the_kept_checkpoint_is_chosen_by_test_unless_the_paper_rule_is_the_point(tmp_path):
    """checkpoint.select defaults to "test" (issue 26); the paper grids name "return"; the
    tests blow at the trial's level, or at every level its episodes draw from."""
    spec = load_experiment(write(tmp_path, GOOD)).trials()[0].spec()
    assert spec.checkpoint.select == "test" and spec.checkpoint.test_episodes == 5
    assert spec.checkpoint_test_levels == [spec.wind_level]
    drawn = GOOD.replace("env: {wind_levels: [3, 4], reward: reshaped}", "env: {wind_levels: [3, 4], "
                         "reward: reshaped, settings: {episode_wind_levels: [6, 0, 3, 0]}}")
    assert "episode_wind_levels" in drawn
    spec = load_experiment(write(tmp_path, drawn)).trials()[0].spec()
    assert spec.checkpoint_test_levels == [0, 3, 6]
    for name in ("compare_walking", "compare_level3", "paper"):
        exp = load_experiment(str(ROOT / "experiments" / f"{name}.yaml"))
        assert exp.checkpoint.select == "return", name


def test_with_only_an_error_names_the_entry_as_the_file_numbers_it():
    """--only keeps part of the algorithms; an error still names the entry the user wrote
    (compare_walking.yaml's A3C is its third entry, algorithms[2])."""
    path = str(ROOT / "experiments" / "compare_walking.yaml")
    exp = load_experiment(path, only=("method=a3c",), check_settings=False)
    assert [m.where for m in exp.methods()] == ["algorithms[2]"]
    assert [m.algorithm for m in exp.methods()] == ["a3c"]
    with pytest.raises(ExperimentError, match=r"algorithms\[2\]\.settings.*no_such_setting"):
        load_experiment(path, only=("method=a3c",),
                        overrides=("algorithms[2].settings.no_such_setting=1",))
    resolved = as_file_data(load_experiment(path, only=("method=sac,ddpg-C",), check_settings=False))
    assert [a["name"] for a in resolved["algorithms"]] == ["ddpg", "sac"]
    assert "algorithm_positions" not in resolved and "path" not in resolved


def test_testing_the_online_policy_needs_an_averaged_one(tmp_path):
    text = ("algorithms:\n  - {name: crossq, settings: {policy_average_tau: 0.001}}\n"
            "  - {name: crossq, label: plain}\n"
            "budget: {env_steps: 100}\ncheckpoint: {test_online_policy: true}\n")
    with pytest.raises(ExperimentError, match=r"checkpoint.test_online_policy: plain's policy is not "
                                              r"averaged \(set algorithms\[1\]\.settings\.policy_average_tau"):
        load_experiment(write(tmp_path, text), check_settings=False)
    every = text.replace("label: plain}", "label: plain, settings: {policy_average_tau: 0.01}}")
    exp = load_experiment(write(tmp_path, every, name="every.yaml"), check_settings=False)
    assert exp.checkpoint.test_online_policy
