"""CrossQ and DroQ through RLlib (algos.crossq): the registry, settings errors, the update-to-
data ratio counted, the paper's HER and wind-adaptive exploration, checkpoints, async
sampling; on a tiny env that falls after 25 steps in a steady 2 N wind."""
import sys

import gymnasium as gym
import numpy as np
import pytest
from ray import cloudpickle

from algos.crossq import CrossQ, CrossQConfig, make_config
from algos.crossq.crossq_learner import CRITIC_OPTIMIZER
from algos.crossq.droq import make_config as droq_config
from algos.metrics import EXPLORATION_SIGMA, HER_RELABELED_TRANSITIONS
from algos.registry import build_algorithm_config, known_algorithms

WIND_N = 2.0


class WindyFall(gym.Env):
    """Falls (terminated, info fell) after 25 steps; the wind force reads WIND_N."""

    def __init__(self, config=None):
        self.observation_space = gym.spaces.Box(-1.0, 1.0, (3,), np.float32)
        self.action_space = gym.spaces.Box(-1.0, 1.0, (2,), np.float32)
        self._t = 0

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self._t = 0
        return self.np_random.uniform(-1, 1, 3).astype(np.float32), {"wind_force_n": WIND_N}

    def step(self, action):
        self._t += 1
        fell = self._t >= 25
        obs = self.np_random.uniform(-1, 1, 3).astype(np.float32)
        return obs, float(-np.square(action).sum()), fell, False, {"fell": fell,
                                                                   "wind_force_n": WIND_N}


# Ray workers cannot import this test file: ship its classes (the env) by value.
cloudpickle.register_pickle_by_value(sys.modules[__name__])

TINY = dict(actor_hiddens=[16], critic_hiddens=[16], train_batch_size=32,
            num_steps_sampled_before_learning_starts=50, replay_buffer_capacity=2000,
            rollout_fragment_length=25)


def _tiny(config):
    return (config.environment(WindyFall).env_runners(num_env_runners=0)
            .reporting(min_sample_timesteps_per_iteration=100, min_time_s_per_iteration=0)
            .debugging(seed=3))


def _critic_steps(algo) -> int:
    learner = algo.learner_group._learner
    opt = learner.get_optimizer("default_policy", CRITIC_OPTIMIZER)
    return int(next(iter(opt.state.values()))["step"])


def test_registry_and_errors_name_the_setting():
    assert {"crossq", "droq"} <= set(known_algorithms())
    crossq, droq = build_algorithm_config("crossq", {}), build_algorithm_config("droq", {})
    assert isinstance(crossq, CrossQConfig) and crossq.algo_class is CrossQ
    assert (crossq.batch_renorm, crossq.target_networks, crossq.updates_per_step) == (True, False, 1.0)
    assert (droq.batch_renorm, droq.target_networks, droq.updates_per_step) == (False, True, 20.0)
    assert (droq.critic_dropout, droq.critic_layer_norm, droq.policy_delay) == (0.01, True, 20)
    assert build_algorithm_config("droq", {"updates_per_step": 5}).updates_per_step == 5
    assert crossq.train_batch_size_per_learner == 256 and crossq.rollout_fragment_length == 64
    with pytest.raises(ValueError, match="DroQ settings: lerning_rate: unknown setting"):
        droq_config(lerning_rate=1e-3)
    with pytest.raises(ValueError, match=r"CrossQ settings: critic_dropout: expected a number in \[0, 1\), got 1.5"):
        make_config(critic_dropout=1.5)
    with pytest.raises(ValueError, match="CrossQ settings: target_networks: true with batch_renorm: true"):
        make_config(target_networks=True)
    # Tune's to_dict() round trip keeps the settings; validate() checks them again.
    again = CrossQ.get_default_config().update_from_dict(droq.to_dict())
    assert again.settings() == droq.settings()
    again.critic_layer_norm = "yes"
    with pytest.raises(ValueError, match="CrossQ settings: critic_layer_norm: expected true or false, got 'yes'"):
        again.environment(WindyFall).validate()


@pytest.mark.slow
@pytest.mark.parametrize("make, utd", [(make_config, 3.0), (droq_config, 4.0)],
                         ids=["crossq-utd3", "droq-utd4"])
def test_utd_runs_that_many_updates_per_env_step(ray_local, make, utd):
    algo = _tiny(make(**TINY, updates_per_step=utd)).build_algo()
    try:
        for _ in range(2):
            result = algo.train()
        credited = result["off_policy"]["env_steps_credited_lifetime"]
        updates = result["learners"]["__all_modules__"]["num_updates_lifetime"]
        # Learning starts at 50 env steps: the 25-step fragments from the one that reaches 50
        # earn updates, utd each.
        assert credited == result["env_runners"]["num_env_steps_sampled_lifetime"] - 25
        assert updates == utd * credited
        assert _critic_steps(algo) == updates  # each update one critic optimizer step
        assert result["off_policy"]["updates_per_env_step"] == pytest.approx(utd)
    finally:
        algo.stop()


@pytest.mark.slow
def test_her_and_wind_adaptive_exploration_work_as_for_ddpg(ray_local):
    config = _tiny(make_config(**TINY, her=True, her_window=20, her_bonus=0.1,
                               adaptive_exploration=True, gaussian_sigma=0.05,
                               updates_per_step=0.5))
    algo = config.build_algo()
    try:
        for _ in range(2):
            result = algo.train()
        # 25-step episodes that fall: 5 transitions relabeled per episode.
        assert result[HER_RELABELED_TRANSITIONS] == algo.replay_buffer.num_relabeled >= 5 * 4
        # sigma(f) = 0.05 + 0.3 max(0, 2 - 0.35) for every action after learning started
        # (the uniform warm-up's actions carry no sigma).
        assert float(result["env_runners"][EXPLORATION_SIGMA]) == pytest.approx(
            0.05 + 0.3 * (WIND_N - 0.35))
    finally:
        algo.stop()
    with pytest.raises(ValueError, match="CrossQ settings: wind_force_info_key: 'wind': the "
                                         "env emits no such info key"):
        _tiny(make_config(**TINY, adaptive_exploration=True, wind_force_info_key="wind")).build_algo()


@pytest.mark.slow
def test_a_restored_crossq_has_its_buffer_temperature_and_statistics_back(ray_local, tmp_path):
    from ray.rllib.algorithms.algorithm import Algorithm

    algo = _tiny(make_config(**TINY, her=True, policy_delay=1)).build_algo()
    try:
        algo.train()
        path = algo.save_to_path(str(tmp_path / "ckpt"))
        learner_state = algo.learner_group._learner.module["default_policy"].state_dict()
        buffered, credit = len(algo.replay_buffer), algo._update_credit
    finally:
        algo.stop()
    assert learner_state["log_alpha"].item() != 0.0
    assert learner_state["critic.q1.0.steps"].item() > 0
    restored = Algorithm.from_checkpoint(path)
    try:
        assert len(restored.replay_buffer) == buffered >= 100
        assert restored._update_credit == pytest.approx(credit)
        state = restored.learner_group._learner.module["default_policy"].state_dict()
        for key in ("log_alpha", "critic.q1.0.running_mean", "critic.q1.0.steps", "pi.0.running_var"):
            assert np.array_equal(state[key].numpy(), learner_state[key].numpy()), key
        # The env runner's policy got the statistics with the weights.
        runner = restored.get_module().get_state()
        np.testing.assert_array_equal(runner["pi.0.running_var"], learner_state["pi.0.running_var"].numpy())
        result = restored.train()
        assert result["env_runners"]["num_env_steps_sampled_lifetime"] >= 200
    finally:
        restored.stop()


@pytest.mark.slow
def test_crossq_async_sampling_keeps_the_update_ratio(ray_local):
    config = _tiny(make_config(**TINY, updates_per_step=0.5, async_sampling=True)).env_runners(
        num_env_runners=1, num_cpus_per_env_runner=0)
    algo = config.build_algo()
    try:
        for _ in range(3):
            result = algo.train()
        updates = result["learners"]["__all_modules__"]["num_updates_lifetime"]
        credited = result["off_policy"]["env_steps_credited_lifetime"]
        assert abs(updates - 0.5 * credited) <= 1, (updates, credited)
        assert result["off_policy"]["policy_lag_updates_max"] <= 13
    finally:
        algo.stop()
