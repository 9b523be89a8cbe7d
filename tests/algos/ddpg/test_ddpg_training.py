"""End to end through RLlib: DDPG learns Pendulum-v1; checkpoints restore and keep training."""
import numpy as np
import pytest

from algos.ddpg import make_config

# Small networks and batch keep this test short; the paper-sized figure is in the report.
SMALL = dict(
    actor_hiddens=[64, 64], critic_hiddens=[64, 64], train_batch_size=64,
    num_steps_sampled_before_learning_starts=500, ou_theta=0.15, ou_sigma=0.3, ou_dt=1.0,
)


def _pendulum(seed, **settings):
    return (
        make_config(**{**SMALL, **settings})
        .environment("Pendulum-v1")
        .env_runners(num_env_runners=0)
        .evaluation(evaluation_num_env_runners=0, evaluation_duration=5, evaluation_duration_unit="episodes")
        .debugging(seed=seed)
    )


def _eval_return(algo):
    return algo.evaluate()["env_runners"]["episode_return_mean"]


@pytest.mark.slow
def test_ddpg_learns_pendulum(ray_local):
    algo = _pendulum(seed=0).build_algo()
    try:
        before = _eval_return(algo)
        steps = 0
        while steps < 6000:
            result = algo.train()
            steps = result["env_runners"]["num_env_steps_sampled_lifetime"]
        after = _eval_return(algo)
    finally:
        algo.stop()
    # A random-weight deterministic policy scores about -1200..-1600 on Pendulum; a policy
    # that learned to swing up and balance scores above about -400.
    assert after > before + 400, (before, after)
    assert after > -700, (before, after)
    learner = result["learners"]["default_policy"]
    assert np.isfinite(learner["qf_loss"]) and np.isfinite(learner["policy_loss"])


def test_checkpoint_restore_continues_training(ray_local, tmp_path):
    from ray.rllib.algorithms.algorithm import Algorithm

    # the default stores the replay buffer in checkpoints: the restored run has it back
    config = _pendulum(seed=1, num_steps_sampled_before_learning_starts=100, train_batch_size=32,
                       her=True, actor_hiddens=[16], critic_hiddens=[16])
    algo = config.reporting(min_sample_timesteps_per_iteration=200).build_algo()
    try:
        algo.train()
        path = algo.save_to_path(str(tmp_path / "ckpt"))
        weights = algo.get_module().get_state()
        buffered = len(algo.replay_buffer)
    finally:
        algo.stop()
    restored = Algorithm.from_checkpoint(path)
    try:
        w2 = restored.get_module().get_state()
        for k, v in weights.items():
            np.testing.assert_array_equal(v, w2[k])
        assert len(restored.replay_buffer) == buffered > 0
        result = restored.train()
        # the lifetime counters continue from the checkpoint
        assert result["env_runners"]["num_env_steps_sampled_lifetime"] >= 400
        assert result["learners"]["__all_modules__"]["num_updates_lifetime"] >= 200
        w3 = restored.get_module().get_state()
        assert any(not np.array_equal(v, w3[k]) for k, v in weights.items())
        assert "her_relabeled_transitions" in result
    finally:
        restored.stop()
