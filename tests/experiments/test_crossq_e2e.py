"""CrossQ and DroQ end to end on the biped through the experiment machinery: `gustwind train`
on a few hundred env steps each (Tune, RLlib, MLflow, checkpoint tests, the evaluation), then
`gustwind evaluate` on a trial's checkpoint; and the committed fast_walk.yaml's smoke block."""
import pytest
from mlflow.tracking import MlflowClient

from gw_exp_helpers import ROOT, gustwind

pytestmark = pytest.mark.slow

EXPERIMENT = """
name: fastq
env: {wind_levels: [3], reward: reshaped, settings: {profile: mathworks}}
algorithms:
  - name: crossq
    settings: {actor_hiddens: [16, 16], critic_hiddens: [32, 32], train_batch_size: 16,
               num_steps_sampled_before_learning_starts: 100, rollout_fragment_length: 25,
               her: true, her_bonus: 0.1, adaptive_exploration: true, policy_average_tau: 0.05}
  - name: droq
    settings: {actor_hiddens: [16, 16], critic_hiddens: [32, 32], train_batch_size: 16,
               num_steps_sampled_before_learning_starts: 100, rollout_fragment_length: 25,
               updates_per_step: 3, policy_average_tau: 0.05,
               mirror_augmentation: true}   # gustrun hands the learner the biped's reflection
seeds: [0]
budget: {env_steps: 300, iteration_env_steps: 100}
checkpoint: {every_iterations: 1, select: test, test_episodes: 1, test_online_policy: true}
evaluation: {episodes: 1, video: false}
resources: {local_num_cpus: 1, max_concurrent_trials: 1}
"""


@pytest.fixture(scope="module")
def fastq_run(tmp_path_factory):
    cwd = tmp_path_factory.mktemp("fastq")
    (cwd / "fastq.yaml").write_text(EXPERIMENT)
    out = gustwind("train", "fastq.yaml", "--local", cwd=cwd, timeout=1200)
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-3000:]
    client = MlflowClient(f"sqlite:///{cwd}/mlflow.db")
    exp = client.get_experiment_by_name("fastq")
    runs = client.search_runs([exp.experiment_id], filter_string="tags.role = 'trial'")
    return cwd, client, {r.data.tags["algorithm"]: r for r in runs}


def test_crossq_and_droq_train_test_and_evaluate_on_the_biped(fastq_run):
    cwd, client, runs = fastq_run
    assert sorted(runs) == ["crossq", "droq"]
    for algo, utd in (("crossq", 1.0), ("droq", 3.0)):
        run = runs[algo]
        assert run.info.status == "FINISHED"
        m = run.data.metrics
        assert m["train/env_steps"] >= 300
        assert m["train/updates_per_env_step"] == pytest.approx(utd)
        for key in ("loss/qf_loss", "loss/policy_loss", "loss/alpha_loss",
                    "checkpoint_test/walking_rate", "eval/distance_m_mean"):
            assert key in m, (algo, key)
        tests = client.get_metric_history(run.info.run_id, "checkpoint_test/episodes")
        assert len(tests) == 3  # one deterministic test per 100-step iteration
        # test_online_policy: the online policy tested at the same checkpoints, and it is
        # another policy than the tested average (tau 0.05 over a couple of hundred updates)
        online = client.get_metric_history(run.info.run_id, "checkpoint_test_online/return_mean")
        averaged = client.get_metric_history(run.info.run_id, "checkpoint_test/return_mean")
        assert [m.step for m in online] == [m.step for m in averaged] and len(online) == 3
        assert online[-1].value != averaged[-1].value, algo
    crossq = runs["crossq"].data.metrics
    assert crossq["her/relabeled_transitions"] > 0
    # The added noise's scale, wind-adaptive from a base of 0 (at level 3 the wind is mostly
    # below the 0.35 N threshold; tests/baselines/test_crossq.py checks the law itself).
    assert crossq["explore/sigma"] >= 0
    trial = next((cwd / "runs" / "fastq").glob("*/crossq_wind3_seed0_*"))
    out = gustwind("evaluate", str(trial), "--wind-level", "3", "--episodes", "1", cwd=cwd)
    assert out.returncode == 0, out.stderr[-2000:]
    assert "wind level 3: distance in 10 s" in out.stdout
    # Exported (the mode of the squashed Gaussian, batch renorm on its running statistics),
    # the policy file walks the same episodes as the checkpoint.
    import json

    policy = cwd / "crossq.pt"
    out = gustwind("export", str(trial), "--out", str(policy), cwd=cwd)
    assert out.returncode == 0, out.stderr[-2000:]
    verdicts = []
    for source in (trial, policy):
        out = gustwind("evaluate", str(source), "--episodes", "2", "--json", cwd=cwd)
        assert out.returncode == 0, out.stderr[-2000:]
        verdicts.append(json.loads(out.stdout.strip().splitlines()[-1]))
    for key in ("distance_m_mean", "return_mean", "length_mean"):
        assert verdicts[1][key] == pytest.approx(verdicts[0][key], abs=1e-4), key


def test_the_fast_walk_recipe_runs_on_both_cores(tmp_path):
    out = gustwind("train", str(ROOT / "experiments" / "fast_walk.yaml"), "--local", "--smoke",
                   cwd=tmp_path, timeout=1200)
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-3000:]
    client = MlflowClient(f"sqlite:///{tmp_path}/mlflow.db")
    exp = client.get_experiment_by_name("fast_walk")
    (run,) = client.search_runs([exp.experiment_id], filter_string="tags.role = 'trial'")
    assert run.info.status == "FINISHED" and run.data.metrics["train/env_steps"] >= 300
    assert "train/policy_lag_updates_max" in run.data.metrics  # async sampling ran
    assert run.data.params["rllib.policy_average_tau"] == "0.001"  # the averaged policy
    assert "eval/walking_rate" in run.data.metrics  # ... is what the evaluation ran


def test_the_robustness_map_of_a_trial_prints_only_its_own_lines(fastq_run):
    """`gustwind evaluate TRIAL --robustness --workers 2`: each worker process loads the
    RLModule itself, and drops RLlib's known notices as the driver does."""
    cwd, _, _ = fastq_run
    trial = next((cwd / "runs" / "fastq").glob("*/crossq_wind3_seed0_*"))
    out = gustwind("evaluate", str(trial), "--robustness", "--wind-level", "0", "3",
                   "--directions", "tail", "--episodes", "1", "--workers", "2",
                   "--out", "map", cwd=cwd)
    assert out.returncode == 0, out.stderr[-2000:]
    assert "[2/2] level" in out.stdout
    console = out.stdout + out.stderr
    assert "RLModule(config" not in console and "DeprecationWarning" not in console, console[-2000:]
