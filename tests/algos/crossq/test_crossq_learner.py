"""CrossQ's and DroQ's update (algos.crossq.crossq_learner): the losses by hand, the joint
(s, a)/(s', a') pass through one batch-renorm call, no target networks in CrossQ and DroQ's
Polyak targets, the policy delay, CrossQ's Adam, and the policy's own seeded samples."""
import math

import gymnasium as gym
import numpy as np
import pytest
import torch

from algos.crossq import make_config
from algos.crossq.batch_renorm import BatchRenorm1d
from algos.crossq.crossq_learner import (ACTOR_OPTIMIZER, ALPHA_OPTIMIZER, CRITIC_OPTIMIZER,
                                         critic_loss, squashed_gaussian_sample, td_target)
from algos.crossq.droq import make_config as droq_config
from ray.rllib.core.distribution.torch.torch_distribution import TorchSquashedGaussian

OBS = gym.spaces.Box(-1, 1, (5,), np.float32)
ACT = gym.spaces.Box(-1, 1, (2,), np.float32)
B = 8


def _learner(make=make_config, **settings):
    settings = {"actor_hiddens": [16], "critic_hiddens": [32], "train_batch_size": B, **settings}
    config = make(**settings).environment(observation_space=OBS, action_space=ACT).debugging(seed=1)
    return config.build_learner(env=None, spaces={"__env__": (OBS, ACT), "default_policy": (OBS, ACT)})


def _arrays(updates=1, seed=0):
    rng = np.random.default_rng(seed)
    return {
        "obs": rng.standard_normal((updates, B, 5)).astype(np.float32),
        "actions": rng.uniform(-1, 1, (updates, B, 2)).astype(np.float32),
        "rewards": rng.standard_normal((updates, B)).astype(np.float32),
        "next_obs": rng.standard_normal((updates, B, 5)).astype(np.float32),
        "terminateds": (rng.random((updates, B)) < 0.3).astype(np.float32),
    }


def _module(learner):
    return learner.module["default_policy"].unwrapped()


def _steps(learner, name):
    opt = learner.get_optimizer("default_policy", name)
    states = [opt.state[p] for g in opt.param_groups for p in g["params"] if p in opt.state]
    return int(states[0]["step"]) if states else 0


def test_the_losses_by_hand():
    q = torch.tensor([[1.0, 2.0], [0.0, -1.0]])       # (B=2, two Q nets)
    y = torch.tensor([2.0, 1.0])
    # 1/2 [mean((1-2)^2, (0-1)^2) + mean((2-2)^2, (-1-1)^2)] = 1/2 (1 + 2)
    assert critic_loss(q, y).item() == pytest.approx(1.5)
    q_next = torch.tensor([[3.0, 1.0], [4.0, 5.0]])
    got = td_target(torch.tensor([1.0, 0.5]), torch.tensor([0.0, 1.0]), q_next,
                    torch.tensor([-2.0, 7.0]), gamma=0.9, alpha=0.5)
    # row 0: 1 + 0.9 (min(3, 1) - 0.5 (-2)) = 2.8; row 1 terminated: 0.5
    np.testing.assert_allclose(got.numpy(), [2.8, 0.5], rtol=1e-6)


def test_the_policys_samples_are_rllibs_squashed_gaussian_from_its_own_stream():
    logits = torch.tensor([[0.3, -1.2, -0.5, 0.4], [2.0, 0.0, 1.0, -9.0]])  # -9: clipped to -5
    g1, g2 = torch.Generator().manual_seed(5), torch.Generator().manual_seed(5)
    action, logp = squashed_gaussian_sample(logits, g1)
    again, _ = squashed_gaussian_sample(logits, g2)
    assert torch.equal(action, again) and action.abs().max() < 1
    dist = TorchSquashedGaussian.from_logits(logits)
    np.testing.assert_allclose(logp.numpy(), dist.logp(action).numpy(), rtol=1e-4, atol=1e-4)


def test_crossq_runs_s_and_s_prime_through_one_batch_renorm_call():
    learner = _learner(policy_delay=1)
    module = _module(learner)
    calls = {}

    def hook(layer, inputs, output):
        calls.setdefault(layer, []).append((layer.training, inputs[0].shape[0], inputs[0].clone()))

    for layer in module.modules():
        if isinstance(layer, BatchRenorm1d):
            layer.register_forward_hook(hook)
    a = _arrays()
    critic_in = [module.critic.q1[0], module.critic.q2[0]]
    learner.update_from_arrays(a, 100)
    for q in (module.critic.q1, module.critic.q2):
        for layer in (m for m in q if isinstance(m, BatchRenorm1d)):
            # One training pass over 2B rows (the critic update), one on running statistics
            # over B rows (the actor's loss).
            assert [(t, n) for t, n, _ in calls[layer]] == [(True, 2 * B), (False, B)]
            assert int(layer.steps) == 1
    for layer in critic_in:
        x = calls[layer][0][2]
        np.testing.assert_allclose(x[:B, :5].numpy(), a["obs"][0])
        np.testing.assert_allclose(x[B:, :5].numpy(), a["next_obs"][0])
        np.testing.assert_allclose(x[:B, 5:].numpy(), a["actions"][0])
        # The running statistics saw the concatenated batch: 0 + 0.01 (mean of 2B rows).
        np.testing.assert_allclose(layer.running_mean.numpy(), 0.01 * x.mean(0).numpy(),
                                   rtol=1e-5, atol=1e-7)
    # The policy: the next action on running statistics, its loss on batch statistics.
    pi_in = module.pi[0]
    assert [(t, n) for t, n, _ in calls[pi_in]] == [(False, B), (True, B)]
    assert module.training and all(m.training for m in module.modules())


def test_crossq_has_no_target_networks():
    learner = _learner()
    module = _module(learner)
    learner.update_from_arrays(_arrays(updates=4), 100)
    assert not hasattr(module, "target_critic") and module.get_target_network_pairs() == []
    assert learner.num_target_updates == 0
    assert not any("target" in k for k in module.state_dict())


def test_droq_steps_its_target_critics_by_polyak_every_update():
    learner = _learner(droq_config, tau=0.1, policy_delay=1)
    module = _module(learner)
    before = [p.detach().clone() for p in module.target_critic.parameters()]
    learner.update_from_arrays(_arrays(), 100)
    for old, online, target in zip(before, module.critic.parameters(),
                                   module.target_critic.parameters()):
        torch.testing.assert_close(target, old + 0.1 * (online.detach() - old))
    learner.update_from_arrays(_arrays(updates=3, seed=1), 100)
    assert learner.num_target_updates == 4


def test_the_policy_and_temperature_step_every_policy_delay_critic_updates():
    learner = _learner(policy_delay=3)
    module = _module(learner)
    pi0 = [p.detach().clone() for p in module.pi.parameters()]
    out = learner.update_from_arrays(_arrays(updates=2), 100)
    assert out["num_actor_updates"] == 0 and out["num_updates"] == 2
    assert all(torch.equal(a, b) for a, b in zip(pi0, module.pi.parameters()))
    out = learner.update_from_arrays(_arrays(updates=5, seed=1), 100)
    assert out["num_actor_updates"] == 2  # critic updates 3 and 6
    assert (_steps(learner, CRITIC_OPTIMIZER), _steps(learner, ACTOR_OPTIMIZER),
            _steps(learner, ALPHA_OPTIMIZER)) == (7, 2, 2)
    assert module.log_alpha.item() != 0.0
    for key in ("qf_loss", "policy_loss", "alpha_loss", "alpha_value", "qf_mean"):
        assert math.isfinite(out[key]), key


def test_crossqs_adam_and_droqs():
    for make, betas, lr in ((make_config, (0.5, 0.999), 1e-3), (droq_config, (0.9, 0.999), 3e-4)):
        learner = _learner(make)
        for name in (CRITIC_OPTIMIZER, ACTOR_OPTIMIZER, ALPHA_OPTIMIZER):
            group = learner.get_optimizer("default_policy", name).param_groups[0]
            assert group["lr"] == pytest.approx(lr)
            assert group["betas"] == (betas if name != ALPHA_OPTIMIZER else (0.9, 0.999))
            assert group["fused"] in (True, None)  # fused where torch has the kernel


def test_a_non_finite_loss_stops_the_update_with_the_fix():
    learner = _learner()
    a = _arrays()
    a["rewards"][0, 0] = np.inf
    with pytest.raises(FloatingPointError, match="CrossQ update 1-1: non-finite loss"):
        learner.update_from_arrays(a, 100)


def _float_tensors(net):
    return [t for t in list(net.parameters()) + list(net.buffers()) if t.is_floating_point()]


def test_the_averaged_policy_follows_pi_by_polyak_after_each_policy_step():
    assert _module(_learner()).average_pi is None  # off by default
    learner = _learner(policy_average_tau=0.25, policy_delay=2)
    module = _module(learner)
    avg, pi = module.average_pi, module.pi
    assert all(torch.equal(a, b) for a, b in zip(_float_tensors(avg), _float_tensors(pi)))
    assert not any(p.requires_grad for p in avg.parameters())
    start = [t.detach().clone() for t in _float_tensors(avg)]
    learner.update_from_arrays(_arrays(), 100)  # critic update 1: no policy step
    assert all(torch.equal(a, b) for a, b in zip(_float_tensors(avg), start))
    learner.update_from_arrays(_arrays(seed=1), 100)  # critic update 2: a policy step
    moved = 0
    for old, online, got in zip(start, _float_tensors(pi), _float_tensors(avg)):
        # weights, and batch renorm's running statistics (its step counter is not averaged)
        torch.testing.assert_close(got, old + 0.25 * (online.detach() - old))
        moved += int(not torch.equal(got, old))
    assert moved > 0


def test_inference_acts_with_the_averaged_policy_and_exploration_with_pi():
    from ray.rllib.core.columns import Columns

    learner = _learner(policy_average_tau=0.01)
    module = _module(learner)
    module.eval()
    obs = torch.randn(4, 5)
    with torch.no_grad():
        for p in module.pi.parameters():
            p.add_(0.5)
        explore = module.forward_exploration({Columns.OBS: obs})[Columns.ACTION_DIST_INPUTS]
        infer = module.forward_inference({Columns.OBS: obs})[Columns.ACTION_DIST_INPUTS]
    torch.testing.assert_close(explore, module.pi(obs))
    torch.testing.assert_close(infer, module.average_pi(obs))
    assert not torch.allclose(explore, infer)
    # The env runners' (inference-only) state carries it: checkpoint tests and export use it.
    state = module.get_state(inference_only=True)
    assert any(k.startswith("average_pi.") for k in state) and not any(
        k.startswith("critic.") for k in state)


def test_the_learning_rates_decay_with_the_sampled_env_steps():
    """lr_decay_env_steps (the shared off-policy setting, issue 26 item 2): the actor's and the
    critics' rates at the share the env steps sampled so far give; the temperature's keeps its
    own; off, nothing moves."""
    learner = _learner(lr_decay_env_steps=1000, lr_final_fraction=0.2, actor_lr=1e-3,
                       critic_lr=2e-3, alpha_lr=5e-4)

    def rates():
        return [learner.get_optimizer("default_policy", name).param_groups[0]["lr"]
                for name in (ACTOR_OPTIMIZER, CRITIC_OPTIMIZER, ALPHA_OPTIMIZER)]

    learner.update_from_arrays(_arrays(), sampled_lifetime=500)  # 1 - 0.8 x 0.5 = 0.6
    assert rates() == pytest.approx([6e-4, 1.2e-3, 5e-4])
    learner.update_from_arrays(_arrays(seed=1), sampled_lifetime=5000)  # past the end: 0.2
    assert rates() == pytest.approx([2e-4, 4e-4, 5e-4])
    plain = _learner(actor_lr=1e-3, critic_lr=2e-3, alpha_lr=5e-4)
    plain.update_from_arrays(_arrays(), sampled_lifetime=5000)
    assert [plain.get_optimizer("default_policy", name).param_groups[0]["lr"]
            for name in (ACTOR_OPTIMIZER, CRITIC_OPTIMIZER, ALPHA_OPTIMIZER)] == pytest.approx(
        [1e-3, 2e-3, 5e-4])


def test_sac_refuses_a_learning_rate_decay():
    from algos.sac import make_config as sac_config

    with pytest.raises(ValueError, match="lr_decay_env_steps"):
        sac_config(lr_decay_env_steps=1000)
    sac_config(lr_decay_env_steps=0)
