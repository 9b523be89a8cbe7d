"""A3C: settings, learning CartPole, asynchrony (no barrier), Tune, Gaussian actions."""
import os
import sys
import time

import gymnasium as gym
import numpy as np
import pytest
import torch
from ray import cloudpickle

from ray.rllib.core.columns import Columns

from algos.a3c import (
    A3C,
    A3C_RESULTS,
    BATCHES_BY_RUNNER,
    NUM_UPDATES,
    POLICY_LAG_MAX,
    POLICY_LAG_MEAN,
    A3CConfig,
    make_config,
)
from algos.registry import build_algorithm_config

# Ray workers cannot import this test file: ship its classes (the env) by value.
cloudpickle.register_pickle_by_value(sys.modules[__name__])


def test_settings_and_errors():
    config = make_config(actor_hiddens=[8], critic_hiddens=[16, 4], n_step=7, entropy_coeff=0.1)
    assert isinstance(config, A3CConfig) and config.algo_class is A3C
    assert config.get_rollout_fragment_length() == 7
    assert config.model_config["critic_hiddens"] == [16, 4]
    assert isinstance(build_algorithm_config("a3c", {}), A3CConfig)
    with pytest.raises(ValueError, match="entropy_coef\\b|entropy_coef'"):
        make_config(entropy_coef=0.1)
    with pytest.raises(ValueError, match="replay_buffer_capacity"):
        make_config(replay_buffer_capacity=10)
    bad = make_config().environment("CartPole-v1").env_runners(num_env_runners=0)
    with pytest.raises(ValueError, match="num_env_runners"):
        bad.validate()


def greedy_return(module, episodes: int, seed: int) -> float:
    """Mean return of the deterministic (argmax) policy on CartPole-v1."""
    env = gym.make("CartPole-v1")
    total = 0.0
    for i in range(episodes):
        obs, _ = env.reset(seed=seed + i)
        done = False
        while not done:
            with torch.no_grad():
                logits = module.forward_inference(
                    {Columns.OBS: torch.as_tensor(obs, dtype=torch.float32)[None]}
                )[Columns.ACTION_DIST_INPUTS]
            obs, reward, terminated, truncated, _ = env.step(int(logits.argmax(-1)[0]))
            total += reward
            done = terminated or truncated
    return total / episodes


#: Learning test budget (env steps), the steps at which the greedy policy is evaluated,
#: and the pass mark for the best of those evaluations (CartPole-v1 max 500). Best-of-
#: checkpoints, as the paper tests its best-reward checkpoint: with asynchronous runners a
#: run is not reproducible step for step, and one late snapshot of an A3C CartPole policy
#: can sit in a dip (seed 0 gave 492 once and 128 another time at 25k steps).
CARTPOLE_BUDGET_STEPS = 30_000
CARTPOLE_EVAL_AT = (15_000, 20_000, 25_000, 30_000)
CARTPOLE_PASS_RETURN = 150.0
#: Seed of the learning test; other seeds: GUSTWIND_A3C_TEST_SEED=1 pytest -s -k cartpole.
CARTPOLE_SEED = int(os.environ.get("GUSTWIND_A3C_TEST_SEED", "0"))


@pytest.mark.slow
def test_a3c_learns_cartpole(ray_local):
    config = (
        make_config(
            actor_hiddens=[64, 64], critic_hiddens=[64, 64], actor_lr=1e-3, critic_lr=1e-3,
            n_step=20, entropy_coeff=0.01,
        )
        .environment("CartPole-v1")
        .env_runners(num_env_runners=2, num_envs_per_env_runner=4, num_cpus_per_env_runner=0.5)
        .debugging(seed=CARTPOLE_SEED)
    )
    algo = config.build_algo()
    try:
        before = greedy_return(algo.get_module(), episodes=5, seed=100)
        lags, steps, t0, evals = [], 0, time.time(), {}
        pending = list(CARTPOLE_EVAL_AT)
        while steps < CARTPOLE_BUDGET_STEPS:
            result = algo.train()
            steps = result["env_runners"]["num_env_steps_sampled_lifetime"]
            lags.append(result[A3C_RESULTS][POLICY_LAG_MEAN])
            while pending and steps >= pending[0]:
                evals[int(steps)] = greedy_return(algo.get_module(), episodes=3, seed=100)
                pending.pop(0)
        best = max(evals.values())
        print(
            f"A3C CartPole seed {CARTPOLE_SEED}: greedy return {before:.1f} -> "
            f"{ {k: round(v, 1) for k, v in evals.items()} } (best {best:.1f}) in "
            f"{time.time() - t0:.0f} s; mean policy lag {np.mean(lags):.2f} updates"
        )
        assert before < 100.0  # seeds 0-2 measured 9.6, 37.8, 40.4
        assert best >= CARTPOLE_PASS_RETURN
    finally:
        algo.stop()


class SlowOnSecondRunner(gym.Wrapper):
    """CartPole whose env runner 2 takes 20 ms a step (runner 1 runs at full speed)."""

    def __init__(self, config):
        super().__init__(gym.make("CartPole-v1"))
        self._delay_s = 0.02 if config.worker_index == 2 else 0.0

    def step(self, action):
        if self._delay_s:
            time.sleep(self._delay_s)
        return self.env.step(action)


@pytest.mark.slow
def test_runners_do_not_wait_for_each_other(ray_local):
    """A slow runner does not hold the fast one back, and its batches show the lag."""
    config = (
        make_config(actor_hiddens=[16], critic_hiddens=[16], n_step=10)
        .environment(SlowOnSecondRunner)
        .env_runners(num_env_runners=2, num_envs_per_env_runner=1, num_cpus_per_env_runner=0.5)
        .reporting(min_time_s_per_iteration=3)
    )
    algo = config.build_algo()
    try:
        algo.train()  # warm-up (actors start)
        result = algo.train()
        a3c = result[A3C_RESULTS]
        by_runner = a3c[BATCHES_BY_RUNNER]
        fast, slow = by_runner.get("1", 0), by_runner.get("2", 0)
        print(f"batches per runner in 3 s: fast {fast}, slow {slow}; lag max {a3c[POLICY_LAG_MAX]}")
        # The slow runner needs >= 10 x 20 ms = 0.2 s per fragment: at most ~15 in 3 s.
        assert 1 <= slow <= 16
        # Under a barrier the fast runner would deliver as many as the slow one; 2x leaves
        # room for a loaded 2-core machine.
        assert fast >= 2 * slow
        assert a3c[NUM_UPDATES] == fast + slow
        # A slow runner's batch waits for the fast runner's updates in between.
        assert a3c[POLICY_LAG_MAX] >= 2
        # The driver's module (get_module, checkpoints) is the learner's newest one.
        learner_state = algo.learner_group.get_state(
            components="learner/rl_module/default_policy", inference_only=True
        )["learner"]["rl_module"]["default_policy"]
        driver_state = algo.get_module().get_state(inference_only=True)
        for key, value in driver_state.items():
            np.testing.assert_allclose(np.asarray(value), np.asarray(learner_state[key]))
    finally:
        algo.stop()


@pytest.mark.slow
def test_a3c_gaussian_runs_under_tune(ray_local, tmp_path):
    from ray import tune

    config = (
        make_config(actor_hiddens=[16], critic_hiddens=[16], n_step=10)
        .environment("Pendulum-v1")
        .env_runners(num_env_runners=2, num_cpus_per_env_runner=0.5)
        .debugging(seed=1)
    )
    tuner = tune.Tuner(
        config.algo_class,
        param_space=config,
        run_config=tune.RunConfig(
            stop={"training_iteration": 2},
            storage_path=str(tmp_path),
            verbose=0,
            checkpoint_config=tune.CheckpointConfig(checkpoint_at_end=True),
        ),
    )
    results = tuner.fit()
    assert not results.errors, results.errors
    metrics = results[0].metrics
    assert metrics[A3C_RESULTS][NUM_UPDATES] > 0
    learner = metrics["learners"]["default_policy"]
    assert np.isfinite(learner["policy_loss"]) and learner["action_std_mean"] > 0

    # The checkpoint restores into a working A3C that goes on learning.
    restored = A3C.from_checkpoint(results[0].checkpoint.path)
    try:
        # The learned log-std (logged before the iteration's last update) came back.
        std = restored.get_module()._log_std.exp().mean().item()
        assert std == pytest.approx(learner["action_std_mean"], abs=0.01)
        assert std != 0.5  # not the fresh initial value
        result = restored.train()
        assert result[A3C_RESULTS][NUM_UPDATES] > 0
    finally:
        restored.stop()
