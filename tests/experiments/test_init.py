"""`algorithms[i].init`: a trial that starts from an earlier run's nets (a fine-tune, or a run
going on without its replay buffer), and the one-line errors for a start that cannot work."""
import os
import pathlib

import pytest
import torch
from mlflow.tracking import MlflowClient

from gw_exp_helpers import gustwind

pytestmark = pytest.mark.slow

SOURCE = """
name: {name}
env: {{wind_levels: [3]}}
algorithms:
  - name: {algorithm}
{init}    settings: {{actor_hiddens: [16, 16], critic_hiddens: {critic}, train_batch_size: 16,
               num_steps_sampled_before_learning_starts: {warmup}, policy_average_tau: 0.05{extra}}}
seeds: [0]
budget: {{env_steps: {steps}, iteration_env_steps: 100}}
checkpoint: {{every_iterations: 1, test_episodes: 1}}
evaluation: {{episodes: 1, video: false}}
resources: {{local_num_cpus: 1}}
"""


def experiment(tmp_path, name, *, init=None, init_policy=None, init_with=None,
               algorithm="crossq", critic="[16, 16]", warmup=32, steps=200, extra="") -> str:
    lines = (f"    init: {init}\n" if init else "") + (
        f"    init_policy: {init_policy}\n" if init_policy else "") + (
        f"    init_with: {init_with}\n" if init_with else "")
    text = SOURCE.format(name=name, algorithm=algorithm, critic=critic, warmup=warmup,
                         steps=steps, init=lines, extra=extra)
    path = tmp_path / f"{name}.yaml"
    path.write_text(text)
    return str(path)


def module_state(checkpoint) -> dict:
    import algos.registry  # noqa: F401
    from ray.rllib.core.rl_module.rl_module import RLModule

    from gustrun.evaluate import MODULE_SUBDIR

    return RLModule.from_checkpoint(os.path.join(checkpoint, MODULE_SUBDIR)).state_dict()


@pytest.fixture(scope="module")
def source(tmp_path_factory):
    """A trained tiny CrossQ trial (two iterations, learning from env step 32): its folder."""
    cwd = tmp_path_factory.mktemp("init_source")
    out = gustwind("train", experiment(cwd, "initsrc"), "--local",
                   "--tracking-uri", f"sqlite:///{cwd}/mlflow.db", cwd=cwd)
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-3000:]
    (trial,) = (cwd / "runs" / "initsrc").glob("*/crossq_wind3_seed0_*")
    return trial


def test_a_trial_starts_from_the_checkpoints_nets_and_records_it(source, tmp_path):
    from gustrun.evaluate import find_checkpoint

    start = find_checkpoint(str(source))  # the trial folder's best checkpoint
    # Learning starts after the whole budget: the new trial's first checkpoint holds the nets
    # it started with, untouched.
    # init_policy online: every tensor as it was (a run going on).
    out = gustwind("train", experiment(tmp_path, "initft", init=source, init_policy="online",
                                       warmup=1000, steps=100),
                   "--local", "--tracking-uri", f"sqlite:///{tmp_path}/mlflow.db", cwd=tmp_path)
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-3000:]
    assert f"starts from the nets of {start}" in out.stdout
    (first,) = (tmp_path / "runs" / "initft").glob("*/crossq_wind3_seed0_*/checkpoint_000000")
    have, want = module_state(first), module_state(start)
    assert have.keys() == want.keys()
    assert [k for k in want if not torch.equal(have[k], want[k])] == []
    # ...where the source's other checkpoint differs (it learned between them).
    (other,) = [c for c in pathlib.Path(source).glob("checkpoint_*") if str(c) != start]
    assert any(not torch.equal(module_state(other)[k], want[k]) for k in want)

    client = MlflowClient(f"sqlite:///{tmp_path}/mlflow.db")
    exp = client.get_experiment_by_name("initft")
    (run,) = client.search_runs([exp.experiment_id], filter_string="tags.role = 'trial'")
    assert run.data.params["spec.init_from"] == start
    assert run.data.params["spec.init_policy"] == "online"
    # CrossQ warms up at random by default; a trained start warms up with its own policy.
    assert run.data.params["rllib.random_warmup"] == "false"


def test_a_policy_file_exported_with_its_nets_starts_a_trial_anywhere(source, tmp_path):
    """`gustwind export --with-nets` carries the whole module: a trial started from the file
    (the trial folder gone, as on another machine) begins with the checkpoint's nets."""
    import shutil

    from gustrun.evaluate import find_checkpoint

    start = find_checkpoint(str(source))
    want = module_state(start)
    # By default (init_policy averaged) the policy that explores and learns starts as the
    # averaged policy, the one the source tested and kept; the rest as it was.
    online = [k for k in want if k.startswith("pi.")]
    assert online and any(not torch.equal(want[k], want["average_" + k]) for k in online)
    want.update({k: want["average_" + k] for k in online})
    moved = tmp_path / "elsewhere"
    shutil.copytree(source, moved)
    policy = tmp_path / "walker.pt"
    out = gustwind("export", str(moved), "--out", str(policy), "--with-nets", cwd=tmp_path)
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-3000:]
    shutil.rmtree(moved)
    # The file still evaluates as a policy file does.
    out = gustwind("evaluate", str(policy), "--episodes", "1", "--wind-level", "0", cwd=tmp_path)
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-3000:]

    out = gustwind("train", experiment(tmp_path, "initpt", init=policy, warmup=1000, steps=100),
                   "--local", "--tracking-uri", f"sqlite:///{tmp_path}/mlflow.db", cwd=tmp_path)
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-3000:]
    assert f"starts from the nets of {policy} (its online policy set to its averaged" in out.stdout
    (first,) = (tmp_path / "runs" / "initpt").glob("*/crossq_wind3_seed0_*/checkpoint_000000")
    have = module_state(first)
    assert have.keys() == want.keys()
    assert [k for k in want if not torch.equal(have[k], want[k])] == []


def test_a_start_that_cannot_work_is_one_line_naming_the_field(source, tmp_path):
    from gustrun.schema import ExperimentError, load_experiment
    from gustrun.starts import resolve_starts

    cases = {
        "missing": (dict(init=tmp_path / "nowhere"), "no such file or directory"),
        "algorithm": (dict(init=source, algorithm="ddpg"),
                      "is a crossq trial's; this entry trains ddpg"),
        "nets": (dict(init=source, critic="[32, 16]"),
                 "critic_hiddens: [16, 16] there, [32, 16] here"),
    }
    actor_only = tmp_path / "actor_only.pt"
    assert gustwind("export", str(source), "--out", str(actor_only), cwd=tmp_path).returncode == 0
    cases["policy_only"] = (dict(init=actor_only), "carries its policy only, not the nets")
    for name, (kwargs, message) in cases.items():
        with pytest.raises(ExperimentError) as e:
            resolve_starts(load_experiment(experiment(tmp_path, name, **kwargs)))
        text = str(e.value)
        assert "\n" not in text and "algorithms[0].init: " in text and message in text, text
    # The same nets with other training settings start fine.
    exp = resolve_starts(load_experiment(experiment(tmp_path, "ok", init=source, warmup=500)))
    assert exp.trials()[0].spec().init_from.startswith(str(source))


def test_a_start_can_carry_the_optimisers_and_the_replay_buffer(source, tmp_path):
    """`init_with: [optimizer, replay_buffer]`: the run goes on with its optimisers' moments
    and its transitions (the learning rates this entry's), not fresh ones."""
    import numpy as np

    from gustrun.starts import saved_optimizer_state, saved_replay_buffer

    start = str(max(pathlib.Path(source).glob("checkpoint_*")))  # its last periodic one
    carried = saved_replay_buffer(start, "crossq")
    n = len(carried["arrays"]["obs"])
    assert n >= 200
    out = gustwind("train", experiment(tmp_path, "initcarry", init=start,
                                       init_with="[optimizer, replay_buffer]", warmup=1000,
                                       steps=100, extra=", critic_lr: 0.0005"),
                   "--local", "--tracking-uri", f"sqlite:///{tmp_path}/mlflow.db", cwd=tmp_path)
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-3000:]
    assert (f"starts from the nets of {start}, with its optimisers' state and its replay "
            f"buffer ({n:,} transitions)") in out.stdout
    # Learning starts after the budget: the first checkpoint holds what the start carried.
    (first,) = (tmp_path / "runs" / "initcarry").glob("*/crossq_wind3_seed0_*/checkpoint_000000")
    buffer = saved_replay_buffer(str(first), "crossq")
    assert buffer["total_added"] >= n + 100
    for key, want in carried["arrays"].items():
        np.testing.assert_array_equal(buffer["arrays"][key][:n], want)
    have, want = saved_optimizer_state(str(first)), saved_optimizer_state(start)
    assert have.keys() == want.keys() and len(want) >= 2
    for name in want:
        saved, ours = want[name]["state"], have[name]["state"]
        assert saved["state"].keys() == ours["state"].keys() and saved["state"]
        for index, moments in saved["state"].items():
            for key, value in moments.items():
                np.testing.assert_array_equal(np.asarray(ours["state"][index][key]),
                                              np.asarray(value))
        lrs = {group["lr"] for group in ours["param_groups"]}
        assert lrs == ({0.0005} if "critic" in name else
                       {group["lr"] for group in saved["param_groups"]}), (name, lrs)
    client = MlflowClient(f"sqlite:///{tmp_path}/mlflow.db")
    (run,) = client.search_runs([client.get_experiment_by_name("initcarry").experiment_id],
                                filter_string="tags.role = 'trial'")
    assert run.data.params["spec.init_with"] == '["optimizer", "replay_buffer"]'
    # Without init_with the same start's optimisers start fresh.
    out = gustwind("train", experiment(tmp_path, "initfresh", init=start, warmup=1000,
                                       steps=100),
                   "--local", "--tracking-uri", f"sqlite:///{tmp_path}/mlflow.db", cwd=tmp_path)
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-3000:]
    (fresh,) = (tmp_path / "runs" / "initfresh").glob("*/crossq_wind3_seed0_*/checkpoint_000000")
    assert all(not state["state"]["state"] for state in saved_optimizer_state(str(fresh)).values())
    assert saved_replay_buffer(str(fresh), "crossq")["total_added"] < n


def test_init_with_needs_a_periodic_checkpoint(source, tmp_path):
    from gustrun.schema import ExperimentError, load_experiment
    from gustrun.starts import resolve_starts

    policy = tmp_path / "nets.pt"
    assert gustwind("export", str(source), "--out", str(policy), "--with-nets",
                    cwd=tmp_path).returncode == 0
    cases = {
        "file": (dict(init=policy, init_with="[replay_buffer]"),
                 "algorithms[0].init_with: ", "carries the nets only"),
        "noinit": (dict(init_with="[optimizer]"), "algorithms[0].init_with: ",
                   "give algorithms[0].init too"),
        "unknown": (dict(init=source, init_with="[buffer]"), "algorithms[0].init_with[0]: ",
                    "'optimizer', 'replay_buffer'"),
    }
    # A run saved without its buffer (a real one: its settings say so).
    out = gustwind("train", experiment(tmp_path, "nobuf", warmup=1000, steps=100,
                                       extra=", store_buffer_in_checkpoints: false"),
                   "--local", "--tracking-uri", f"sqlite:///{tmp_path}/mlflow.db", cwd=tmp_path)
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-3000:]
    (nobuf,) = (tmp_path / "runs" / "nobuf").glob("*/crossq_wind3_seed0_*/checkpoint_000000")
    cases["nobuffer"] = (dict(init=nobuf, init_with="[replay_buffer]"),
                         "algorithms[0].init_with: ", "was saved without its replay buffer")
    for name, (kwargs, where, message) in cases.items():
        with pytest.raises(ExperimentError) as e:
            resolve_starts(load_experiment(experiment(tmp_path, name, **kwargs)))
        text = str(e.value)
        assert "\n" not in text and where in text and message in text, text
