"""The steadiness options of DDPG (issue 26 item 2): LayerNorm critics, an averaged actor as
the deterministic policy, learning-rate decay. Each off by default, each doing what it says."""
import numpy as np
import pytest
import torch

from algos.ddpg import make_config
from algos.flat_replay_learner import decayed_lr_fraction, set_decayed_lr
from algos.ddpg.ddpg_rl_module import ConcatCritic, DDPGCritic

TINY = dict(actor_hiddens=[8], critic_hiddens=[8, 8], train_batch_size=16, twin_q=True,
            num_steps_sampled_before_learning_starts=64, rollout_fragment_length=32)


def _algo(seed=0, **settings):
    return (make_config(**{**TINY, **settings}).environment("Pendulum-v1")
            .env_runners(num_env_runners=0).reporting(min_sample_timesteps_per_iteration=128)
            .debugging(seed=seed).build_algo())


@pytest.mark.parametrize("critic_class", [DDPGCritic, ConcatCritic])
def test_layer_norm_critics_normalise_every_hidden_layer(critic_class):
    torch.manual_seed(0)  # the nets' initial weights: the scale check below is exact up to eps
    plain, normed = critic_class(3, 2, [5, 4]), critic_class(3, 2, [5, 4], layer_norm=True)
    norms = [m for m in normed.modules() if isinstance(m, torch.nn.LayerNorm)]
    assert [n.normalized_shape for n in norms] == [(5,), (4,)]
    assert not any(isinstance(m, torch.nn.LayerNorm) for m in plain.modules())
    # A LayerNorm'd layer's output is zero-mean, unit-variance per row before its ReLU: scaling
    # the inputs of the first layer's pre-activations leaves the critic's output unchanged.
    obs, act = torch.randn(6, 3), torch.randn(6, 2)
    if critic_class is DDPGCritic:
        with torch.no_grad():
            normed.action_stream.weight.zero_()
            normed.action_stream.bias.zero_()
            normed.state_stream[0].bias.zero_()
        assert torch.allclose(normed(obs, act), normed(10 * obs, act), rtol=1e-3, atol=1e-3)
    assert normed(obs, act).shape == (6,)


def test_layer_norm_reaches_the_algorithms_critics_and_targets(ray_local):
    algo = _algo(critic_layer_norm=True)
    try:
        module = algo.learner_group._learner.module["default_policy"]
        for name in ("critic", "critic2", "target_critic", "target_critic2"):
            net = getattr(module, name)
            assert sum(isinstance(m, torch.nn.LayerNorm) for m in net.modules()) == 2, name
        assert np.isfinite(algo.train()["learners"]["default_policy"]["qf_loss"])
    finally:
        algo.stop()


def test_the_averaged_actor_trails_the_actor_and_is_the_deterministic_policy(ray_local):
    from ray.rllib.core.columns import Columns

    algo = _algo(policy_average_tau=0.05)
    try:
        module = algo.learner_group._learner.module["default_policy"]
        start = [p.detach().clone() for p in module.average_actor.parameters()]
        assert all(torch.equal(a, b) for a, b in zip(start, module.actor.parameters()))
        algo.train()
        algo.train()
        moved = [p.detach() for p in module.average_actor.parameters()]
        online = [p.detach() for p in module.actor.parameters()]
        assert not all(torch.equal(a, b) for a, b in zip(start, moved))  # it moved ...
        assert not all(torch.equal(a, b) for a, b in zip(moved, online))  # ... but trails
        # Each parameter lies between where it started and where the actor is now (an EMA).
        for s, m, o in zip(start, moved, online):
            assert float((m - s).norm()) < float((o - s).norm()) + 1e-6
        obs = torch.randn(4, 3)
        inference = module.forward_inference({Columns.OBS: obs})[Columns.ACTIONS]
        exploring = module.forward_exploration({Columns.OBS: obs})[Columns.ACTIONS]
        with torch.no_grad():
            assert torch.allclose(inference, module.average_actor(obs))
            assert torch.allclose(exploring, module.actor(obs))
        assert module.inference_actor() is module.average_actor
        # The env runner's module gets the averaged actor with the weights (its tests use it).
        runner_module = algo.get_module()
        for a, b in zip(runner_module.average_actor.parameters(), moved):
            assert torch.allclose(a, b)
    finally:
        algo.stop()
    plain = _algo()
    try:
        module = plain.learner_group._learner.module["default_policy"]
        assert module.average_actor is None and module.inference_actor() is module.actor
    finally:
        plain.stop()


def test_learning_rates_decay_linearly_then_hold():
    assert decayed_lr_fraction(0, 0, 0.1) == 1.0 == decayed_lr_fraction(10**6, 0, 0.1)
    assert decayed_lr_fraction(0, 1000, 0.1) == 1.0
    assert decayed_lr_fraction(500, 1000, 0.1) == pytest.approx(0.55)
    assert decayed_lr_fraction(1000, 1000, 0.1) == pytest.approx(0.1)
    assert decayed_lr_fraction(5000, 1000, 0.1) == pytest.approx(0.1)
    opt = torch.optim.Adam([torch.nn.Parameter(torch.zeros(1))], lr=1e-3)
    set_decayed_lr((opt, 1e-3), sampled_lifetime=250, decay_env_steps=1000, final_fraction=0.2)
    assert opt.param_groups[0]["lr"] == pytest.approx(1e-3 * 0.8)
    set_decayed_lr((opt, 5e-4), sampled_lifetime=250, decay_env_steps=0, final_fraction=0.2)
    assert opt.param_groups[0]["lr"] == pytest.approx(1e-3 * 0.8)  # off: untouched


def test_the_learner_runs_at_the_decayed_rate(ray_local):
    algo = _algo(lr_decay_env_steps=256, lr_final_fraction=0.5, actor_lr=1e-3, critic_lr=2e-3)
    try:
        for _ in range(3):
            sampled = algo.train()["env_runners"]["num_env_steps_sampled_lifetime"]
        learner = algo.learner_group._learner
        actor_lr = learner.get_optimizer("default_policy", "actor").param_groups[0]["lr"]
        critic_lr = learner.get_optimizer("default_policy", "critic").param_groups[0]["lr"]
        assert sampled >= 256
        assert actor_lr == pytest.approx(5e-4) and critic_lr == pytest.approx(1e-3)
    finally:
        algo.stop()


def test_bad_steadiness_settings_are_one_line_errors():
    with pytest.raises(ValueError, match="policy_average_tau"):
        make_config(policy_average_tau=1.5)
    with pytest.raises(ValueError, match="lr_decay_env_steps"):
        make_config(lr_decay_env_steps=-1)
    with pytest.raises(ValueError, match="lr_final_fraction"):
        make_config(lr_final_fraction=2.0)
