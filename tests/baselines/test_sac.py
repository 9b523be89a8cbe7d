"""SAC baseline: settings mapping, errors, the HER buffer, training and Tune runs."""
import sys

import gymnasium as gym
import numpy as np
import pytest
import torch
from ray import cloudpickle

from ray.rllib.env.single_agent_episode import SingleAgentEpisode

from algos.metrics import HER_RELABELED_TRANSITIONS
from algos.registry import build_algorithm_config
from algos.replay.her import HERSettings, her_relabel_count
from algos.sac import GustSAC, GustSACConfig, make_config
from algos.replay import HERTransitionReplayBuffer
from algos.replay.her_episode_buffer import HEREpisodeReplayBuffer
from algos.sac.sac import HER_BUFFER_TYPE, HER_PRIORITIZED_BUFFER_TYPE


def test_settings_map_onto_rllib_sac():
    config = make_config(
        actor_hiddens=[32, 16], critic_hiddens=[32, 16], actor_lr=2e-4, critic_lr=3e-4,
        gamma=0.95, tau=0.01, train_batch_size=64, replay_buffer_capacity=5000,
        num_steps_sampled_before_learning_starts=77, grad_clip=0.5,
    )
    assert isinstance(config, GustSACConfig) and config.algo_class is GustSAC
    assert (config.actor_lr, config.critic_lr, config.gamma, config.tau) == (2e-4, 3e-4, 0.95, 0.01)
    assert config.train_batch_size_per_learner == 64
    assert config.num_steps_sampled_before_learning_starts == 77
    assert config.grad_clip == 0.5
    assert config.rollout_fragment_length == 64 and config.updates_per_step == 1.0
    assert config.replay_buffer_config == {"type": "EpisodeReplayBuffer", "capacity": 5000}
    assert config.model_config["fcnet_hiddens"] == [32, 16]
    assert config.model_config["fusionnet_hiddens"] == []


def test_registry_and_errors_name_the_setting():
    assert isinstance(build_algorithm_config("sac", {}), GustSACConfig)
    with pytest.raises(ValueError, match="lerning_rate"):
        make_config(lerning_rate=1e-3)
    with pytest.raises(ValueError, match="critic_hiddens"):
        make_config(actor_hiddens=[64], critic_hiddens=[32])
    with pytest.raises(ValueError, match="gamma"):
        make_config(gamma=1.5)
    with pytest.raises(ValueError, match="flat_replay"):
        make_config(prioritized_replay=True)
    with pytest.raises(ValueError, match="SAC settings: her_bonus: expected a finite"):
        make_config(her=True, her_bonus=float("inf"))  # HERSettings' bounds
    flat = make_config(her=True, her_window=5)
    assert flat.flat_replay and HERSettings.of(flat) == HERSettings(her=True, her_window=5)
    # Tune's to_dict() round trip keeps the flat-replay settings.
    again = GustSAC.get_default_config().update_from_dict(flat.to_dict())
    assert again.flat_replay and HERSettings.of(again) == HERSettings.of(flat)
    assert again.updates_per_step == 1.0
    # With RLlib's episode buffers the HER switch gives the dotted path, which RLlib's
    # own validate would reject.
    her_config = make_config(her=True, her_window=5, her_bonus=2.0, flat_replay=False)
    assert her_config.replay_buffer_config["type"] == HER_BUFFER_TYPE
    her_config.environment("Pendulum-v1")
    her_config.validate()
    assert her_config.replay_buffer_config["type"] == HER_BUFFER_TYPE  # put back
    prio = make_config(her=True, prioritized_replay=True, flat_replay=False).replay_buffer_config
    assert prio["type"] == HER_PRIORITIZED_BUFFER_TYPE and prio["alpha"] == 0.6


def _chunk(eid, rewards, t_started, terminated=False, truncated=False, fell=False):
    n = len(rewards)
    return SingleAgentEpisode(
        id_=eid,
        observations=[np.zeros(2, np.float32)] * (n + 1),
        actions=[np.zeros(1, np.float32)] * n,
        rewards=list(rewards),
        infos=[{}] * n + [{"fell": fell}],
        terminated=terminated,
        truncated=truncated,
        t_started=t_started,
        len_lookback_buffer=0,
    ).to_numpy()


def test_her_episode_buffer_relabels_like_the_shared_rule():
    buf = HEREpisodeReplayBuffer(capacity=1000, her_window=3, her_bonus=10.0)
    rewards = np.arange(8, dtype=np.float32)
    # One episode arriving in two chunks, ending in a fall after k = 8 steps.
    buf.add([_chunk("fall", rewards[:5], 0)])
    assert buf.num_relabeled == 0  # not done yet
    buf.add([_chunk("fall", rewards[5:], 5, terminated=True, fell=True)])
    # A time-limit truncation and a termination that is not a fall: unchanged.
    buf.add([_chunk("timeout", np.ones(6, np.float32), 0, truncated=True)])
    buf.add([_chunk("other", np.ones(6, np.float32), 0, terminated=True, fell=False)])

    stored = {ep.id_: np.asarray(ep.get_rewards()) for ep in buf.episodes}
    assert her_relabel_count(8, 3) == 5
    np.testing.assert_allclose(stored["fall"][:5], rewards[:5] + 10.0)
    np.testing.assert_allclose(stored["fall"][5:], rewards[5:])
    np.testing.assert_allclose(stored["timeout"], 1.0)
    np.testing.assert_allclose(stored["other"], 1.0)
    assert buf.num_relabeled == 5
    # Samples see the bonus (1-step rewards of the fallen episode are r or r + 10).
    sampled = buf.sample(num_items=200, n_step=1, gamma=0.99, sample_episodes=True)
    got = np.concatenate([ep.get_rewards() for ep in sampled])
    assert (got >= 10.0).any()


class FallAfterSteps(gym.Env):
    """Tiny env: the agent 'falls' (terminated, info fell=True) after 25 steps."""

    def __init__(self, config=None):
        self.observation_space = gym.spaces.Box(-1.0, 1.0, (3,), np.float32)
        self.action_space = gym.spaces.Box(-1.0, 1.0, (2,), np.float32)
        self._t = 0

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self._t = 0
        return self.np_random.uniform(-1, 1, 3).astype(np.float32), {}

    def step(self, action):
        self._t += 1
        fell = self._t >= 25
        obs = self.np_random.uniform(-1, 1, 3).astype(np.float32)
        return obs, float(-np.square(action).sum()), fell, False, {"fell": fell}


# Ray workers cannot import this test file: ship its classes (the env) by value.
cloudpickle.register_pickle_by_value(sys.modules[__name__])


def _tiny(config):
    return (
        config.environment(FallAfterSteps)
        .env_runners(num_env_runners=0)
        .reporting(min_sample_timesteps_per_iteration=100, min_time_s_per_iteration=0)
        .debugging(seed=3)
    )


@pytest.mark.slow
@pytest.mark.parametrize("flat_replay", [True, False])
def test_sac_with_her_trains_and_counts_relabels(ray_local, flat_replay):
    config = _tiny(
        make_config(
            her=True, her_window=20, actor_hiddens=[16], critic_hiddens=[16],
            train_batch_size=32, num_steps_sampled_before_learning_starts=50,
            replay_buffer_capacity=2000, updates_per_step=1.0 / 8, rollout_fragment_length=25,
            flat_replay=flat_replay,
        )
    )
    algo = config.build_algo()
    try:
        for _ in range(2):
            result = algo.train()
        if flat_replay:
            buffer = algo._flat_buffer
            assert isinstance(buffer, HERTransitionReplayBuffer) and buffer.her_settings.her
        else:
            buffer = algo.local_replay_buffer
            assert isinstance(buffer, HEREpisodeReplayBuffer)
        # 25-step episodes that fall: 5 relabeled per episode.
        assert result[HER_RELABELED_TRANSITIONS] == buffer.num_relabeled
        assert result[HER_RELABELED_TRANSITIONS] >= 5 * 4
        assert "qf_loss" in result["learners"]["default_policy"]
        # updates_per_step = 1/8: 3 updates per 25-step fragment once learning started.
        updates = result["learners"]["__all_modules__"]["num_env_steps_trained_lifetime"] / 32
        sampled = result["env_runners"]["num_env_steps_sampled_lifetime"]
        print(f"SAC updates {updates:.0f} for {sampled:.0f} env steps")
        assert 0.08 * (sampled - 75) <= updates <= 0.17 * sampled
    finally:
        algo.stop()


@pytest.mark.slow
@pytest.mark.parametrize("store", [True, False])
def test_a_restored_sac_has_its_flat_buffer_back(ray_local, tmp_path, store):
    from ray.rllib.algorithms.algorithm import Algorithm

    config = _tiny(
        make_config(
            her=True, actor_hiddens=[16], critic_hiddens=[16], train_batch_size=32,
            num_steps_sampled_before_learning_starts=50, replay_buffer_capacity=2000,
            updates_per_step=0.3, rollout_fragment_length=25, store_buffer_in_checkpoints=store,
        )
    )
    algo = config.build_algo()
    try:
        algo.train()
        path = algo.save_to_path(str(tmp_path / "ckpt"))
        buffered, relabeled = len(algo._flat_buffer), algo._flat_buffer.num_relabeled
        credit = algo._update_credit
    finally:
        algo.stop()
    assert buffered >= 100
    restored = Algorithm.from_checkpoint(path)
    try:
        if store:
            assert len(restored._flat_buffer) == buffered
            assert restored._flat_buffer.num_relabeled == relabeled
            assert restored._update_credit == pytest.approx(credit)
        else:
            assert len(restored._flat_buffer) == 0
        result = restored.train()
        assert result["env_runners"]["num_env_steps_sampled_lifetime"] >= 2 * 100
    finally:
        restored.stop()


@pytest.mark.slow
def test_sac_async_sampling_keeps_the_update_ratio_and_bounds_the_lag(ray_local):
    config = _tiny(
        make_config(
            her=True, actor_hiddens=[16], critic_hiddens=[16], train_batch_size=32,
            num_steps_sampled_before_learning_starts=50, replay_buffer_capacity=2000,
            updates_per_step=0.5, rollout_fragment_length=25, async_sampling=True,
        )
    ).env_runners(num_env_runners=1, num_cpus_per_env_runner=0)
    algo = config.build_algo()
    try:
        for _ in range(3):
            result = algo.train()
        updates = result["learners"]["__all_modules__"]["num_updates_lifetime"]
        lag = result["off_policy"]
        # 25-step fragments: the one that reaches 50 steps is the first to earn updates
        credited = result["env_runners"]["num_env_steps_sampled_lifetime"] - 25
        assert lag["env_steps_credited_lifetime"] == credited
        assert abs(updates - 0.5 * credited) <= 1, (updates, credited)
        assert lag["updates_per_env_step"] == pytest.approx(updates / credited)
        assert 0 < lag["policy_lag_updates_max"] <= 13, lag  # one 25-step fragment's updates
        assert result[HER_RELABELED_TRANSITIONS] > 0
    finally:
        algo.stop()


@pytest.mark.slow
def test_sac_runs_under_tune_with_her(ray_local, tmp_path):
    from ray import tune

    config = _tiny(
        make_config(
            her=True, actor_hiddens=[16], critic_hiddens=[16], train_batch_size=32,
            num_steps_sampled_before_learning_starts=50, replay_buffer_capacity=2000,
            updates_per_step=1.0 / 8, rollout_fragment_length=25, flat_replay=False,
        )
    )
    tuner = tune.Tuner(
        config.algo_class,
        param_space=config,
        run_config=tune.RunConfig(
            stop={"training_iteration": 1}, storage_path=str(tmp_path), verbose=0
        ),
    )
    results = tuner.fit()
    assert not results.errors, results.errors
    assert results[0].metrics[HER_RELABELED_TRANSITIONS] > 0


def test_sac_her_with_a_misspelled_fall_key_fails_at_build(ray_local):
    config = _tiny(make_config(her=True, fall_info_key="fel", actor_hiddens=[8], critic_hiddens=[8]))
    with pytest.raises(ValueError, match=r"SAC settings: fall_info_key: 'fel': the env emits no such info key"):
        config.build_algo()


@pytest.mark.parametrize("layout, per_critic", [("concat", (44 + 10) * 400 + 400 + 400 * 300 + 300 + 301),
                                                 ("multi_stream", 443_300 + 301)])
def test_sac_critic_layout_sets_each_critics_shape(layout, per_critic):
    # concat (the default): DDPG's concat critic, [obs, action] -> 400 -> 300 -> Q, so a SAC
    # update costs less (benchmarks/update_cost.py, docs/algorithms.md); multi_stream: RLlib's.
    spec = make_config(critic_layout=layout) if layout != "concat" else make_config()
    spec = spec.get_rl_module_spec(env=None, spaces={
        "default_policy": (gym.spaces.Box(-1, 1, (44,), np.float32),
                           gym.spaces.Box(-1, 1, (10,), np.float32))})
    module = spec.build()
    for encoder, head in ((module.qf_encoder, module.qf), (module.qf_twin_encoder, module.qf_twin)):
        assert sum(p.numel() for p in encoder.parameters()) + sum(
            p.numel() for p in head.parameters()) == per_critic
    q = module.compute_q_values({"obs": torch.zeros(5, 44), "actions": torch.zeros(5, 10)})
    assert q.shape == (5,)
    with pytest.raises(ValueError, match="SAC settings: critic_layout: expected one of"):
        make_config(critic_layout="two_stream")

