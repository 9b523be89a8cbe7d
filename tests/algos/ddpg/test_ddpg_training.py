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
                       actor_hiddens=[16], critic_hiddens=[16])  # Pendulum emits no fall key: no HER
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


def test_td3_switches_and_random_warmup_train_end_to_end(ray_local):
    # TD3 (twin critics, smoothing, delay, concat critic) with a uniform random warm-up:
    # the first 300 stored actions are uniform in [-1, 1], independent from step to step;
    # the ones after come from the actor (plus small noise) and follow the state.
    config = _pendulum(seed=2, num_steps_sampled_before_learning_starts=300, train_batch_size=32,
                       actor_hiddens=[16], critic_hiddens=[16], twin_q=True,
                       target_policy_noise=0.2, policy_delay=2, critic_layout="concat",
                       random_warmup=True, exploration_noise="gaussian", gaussian_sigma=0.05)
    algo = config.reporting(min_sample_timesteps_per_iteration=300).env_runners(
        rollout_fragment_length=300).build_algo()
    try:
        first = algo.train()
        second = algo.train()
        module = algo.learner_group._learner.module["default_policy"].unwrapped()
        assert type(module.critic).__name__ == "ConcatCritic" and hasattr(module, "critic2")
        buf = algo.replay_buffer
        actions = buf.get_state()["arrays"]["actions"]
    finally:
        algo.stop()
    assert len(actions) >= 600
    warm, after = actions[:300, 0], actions[300:600, 0]
    # The buffer holds normalised actions: uniform on [-1, 1] has std 1 / sqrt(3).
    assert np.abs(warm).max() <= 1.0
    assert np.std(warm) == pytest.approx(1 / np.sqrt(3), rel=0.15)
    lag1 = lambda x: np.corrcoef(x[:-1], x[1:])[0, 1]  # noqa: E731
    assert abs(lag1(warm)) < 0.2  # independent draws
    assert lag1(after) > 0.5  # the actor's action follows the smooth pendulum state
    learner = second["learners"]["default_policy"]
    assert np.isfinite(learner["qf_loss"])
    # one update per env step once learning started: the second iteration's 300 new steps
    # brought 300 more updates
    done = [r["learners"]["__all_modules__"]["num_updates_lifetime"] for r in (first, second)]
    assert done[1] - done[0] == 300


def test_a_misspelled_info_key_fails_at_build_naming_the_keys_the_env_emits(ray_local):
    from gustwind import info_keys as K
    from gustwind.env import GustyBipedEnv
    from ray import tune

    tune.register_env("gustwind_keys_biped", lambda cfg: GustyBipedEnv(**cfg))
    config = (make_config(her=True, fall_info_key="fel", actor_hiddens=[8], critic_hiddens=[8])
              .environment("gustwind_keys_biped", env_config={"wind_level": 0})
              .env_runners(num_env_runners=0))
    with pytest.raises(ValueError, match=r"DDPG settings: fall_info_key: 'fel': the env emits no such info key; it emits \[.*'fell'"):
        config.build_algo()
    config = (make_config(adaptive_exploration=True, wind_force_info_key=K.WIND_FORCE_N,
                          her=True, actor_hiddens=[8], critic_hiddens=[8])
              .environment("gustwind_keys_biped", env_config={"wind_level": 0})
              .env_runners(num_env_runners=0))
    config.build_algo().stop()  # the right keys build


@pytest.mark.slow
def test_async_sampling_learns_pendulum_with_the_same_update_ratio(ray_local):
    # One remote env runner samples its next fragment while the learner updates on the last:
    # it must still learn, run updates_per_step updates per env step, and sample with a policy
    # at most one training step's updates (one fragment's, here 64) behind the learner.
    config = _pendulum(seed=0, async_sampling=True).env_runners(
        num_env_runners=1, num_cpus_per_env_runner=0, create_env_on_local_worker=True)
    algo = config.build_algo()
    try:
        before = _eval_return(algo)
        steps, lag_max = 0, 0.0
        while steps < 6000:
            result = algo.train()
            steps = result["env_runners"]["num_env_steps_sampled_lifetime"]
            lag_max = max(lag_max, result["off_policy"].get("policy_lag_updates_max", 0.0))
        after = _eval_return(algo)
        updates = result["learners"]["__all_modules__"]["num_updates_lifetime"]
    finally:
        algo.stop()
    assert after > before + 400, (before, after)
    assert after > -700, (before, after)
    credited = result["off_policy"]["env_steps_credited_lifetime"]
    assert 500 - 64 < steps - credited <= 500  # all but the warm-up (to a 64-step fragment)
    assert abs(updates - credited) <= 1, (updates, credited)
    assert result["off_policy"]["updates_per_env_step"] == pytest.approx(updates / credited)
    assert 0 < lag_max <= 64, lag_max  # it did overlap, and the lag stayed bounded


def test_async_sampling_without_a_remote_runner_is_a_one_line_error():
    with pytest.raises(ValueError, match="DDPG settings: async_sampling: needs at least one remote env runner"):
        _pendulum(seed=0, async_sampling=True).validate()
