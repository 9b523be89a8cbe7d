"""DDPG losses, the update order and soft target updates against hand-computed values."""
import copy

import numpy as np
import pytest
import torch

from algos.ddpg.ddpg_learner import actor_loss, critic_loss, soft_update, td_target
from algos.ddpg.ddpg_rl_module import DDPGActor, DDPGCritic


def test_td_target_hand_values():
    r = torch.tensor([1.0, -2.0, 0.5])
    term = torch.tensor([0.0, 1.0, 0.0])
    q_next = torch.tensor([10.0, 100.0, -4.0])
    y = td_target(r, term, q_next, gamma=0.9)
    # 1 + 0.9*10 ; -2 (terminated: no bootstrap) ; 0.5 + 0.9*(-4)
    np.testing.assert_allclose(y.numpy(), [10.0, -2.0, -3.1], rtol=1e-6)
    assert not y.requires_grad


def test_critic_and_actor_loss_hand_values():
    q = torch.tensor([1.0, 2.0, 3.0])
    y = torch.tensor([1.5, 0.0, 3.0])
    assert critic_loss(q, y).item() == pytest.approx((0.25 + 4.0 + 0.0) / 3)
    assert actor_loss(torch.tensor([2.0, -4.0])).item() == pytest.approx(1.0)


def test_soft_update_hand_values():
    online, target = torch.nn.Linear(2, 1), torch.nn.Linear(2, 1)
    with torch.no_grad():
        online.weight[:] = torch.tensor([[1.0, 2.0]])
        online.bias[:] = 4.0
        target.weight[:] = torch.tensor([[0.0, -2.0]])
        target.bias[:] = 0.0
    soft_update(online, target, tau=0.25)
    np.testing.assert_allclose(target.weight.detach().numpy(), [[0.25, -1.0]])
    np.testing.assert_allclose(target.bias.detach().numpy(), [1.0])


def _tiny_nets():
    torch.manual_seed(0)  # only to pick weights; the test then uses exact arithmetic
    actor = DDPGActor(2, 1, [3])
    critic = DDPGCritic(2, 1, [3])
    return actor, critic


def test_critic_two_stream_forward_by_hand():
    _, critic = _tiny_nets()
    s = torch.tensor([[0.3, -0.7]])
    a = torch.tensor([[0.5]])
    lin_s, lin_a, out = critic.state_stream[0], critic.action_stream, critic.out
    merged = torch.relu(s @ lin_s.weight.T + lin_s.bias + a @ lin_a.weight.T + lin_a.bias)
    expected = merged @ out.weight.T + out.bias
    np.testing.assert_allclose(critic(s, a).detach().numpy(), expected.squeeze(-1).detach().numpy(), rtol=1e-6)


def test_module_layer_sizes_follow_the_paper():
    actor, critic = DDPGActor(44, 10, [400, 300]), DDPGCritic(44, 10, [400, 300])
    shapes = [tuple(p.shape) for p in actor.parameters()]
    assert shapes == [(400, 44), (400,), (300, 400), (300,), (10, 300), (10,)]
    assert tuple(critic.action_stream.weight.shape) == (300, 10)
    assert tuple(critic.out.weight.shape) == (1, 300)
    assert actor(torch.full((1, 44), 50.0)).abs().max() <= 1.0  # tanh output


def test_learner_update_matches_hand_computation():
    """One update through DDPGTorchLearner.update_from_arrays equals the same steps done
    by hand: critic SGD step on L_Q, actor step through the *updated* critic, targets."""
    import gymnasium as gym
    from algos.ddpg import make_config

    config = make_config(
        actor_hiddens=[3], critic_hiddens=[3], actor_lr=0.1, critic_lr=0.05, gamma=0.9, tau=0.2,
        actor_weight_decay=0.0, critic_weight_decay=0.0, grad_clip=None, train_batch_size=2,
    ).environment(
        observation_space=gym.spaces.Box(-1, 1, (2,), np.float32),
        action_space=gym.spaces.Box(-1, 1, (1,), np.float32),
    )
    learner = config.build_learner()
    module = learner.module["default_policy"].unwrapped()
    actor, critic = copy.deepcopy(module.actor), copy.deepcopy(module.critic)
    t_actor, t_critic = copy.deepcopy(module.target_actor), copy.deepcopy(module.target_critic)
    batch = {
        "obs": np.array([[[0.1, 0.2], [-0.3, 0.4]]], np.float32),
        "actions": np.array([[[0.5], [-0.5]]], np.float32),
        "rewards": np.array([[1.0, -1.0]], np.float32),
        "next_obs": np.array([[[0.2, 0.2], [0.0, -0.4]]], np.float32),
        "terminateds": np.array([[0.0, 1.0]], np.float32),
    }
    out = learner.update_from_arrays(batch)

    # by hand, with Adam's first step (moves each parameter by lr * sign(grad))
    tb = {k: torch.from_numpy(v[0]) for k, v in batch.items()}
    with torch.no_grad():
        y = tb["rewards"] + 0.9 * (1 - tb["terminateds"]) * t_critic(tb["next_obs"], t_actor(tb["next_obs"]))
    lq = ((critic(tb["obs"], tb["actions"]) - y) ** 2).mean()
    gq = torch.autograd.grad(lq, list(critic.parameters()))
    with torch.no_grad():
        for p, g in zip(critic.parameters(), gq):
            p -= 0.05 * torch.sign(g)
    lmu = -critic(tb["obs"], actor(tb["obs"])).mean()
    ga = torch.autograd.grad(lmu, list(actor.parameters()))
    with torch.no_grad():
        for p, g in zip(actor.parameters(), ga):
            p -= 0.1 * torch.sign(g)
    assert out["qf_loss"] == pytest.approx(lq.item(), rel=1e-5)
    for mine, ref in ((module.critic, critic), (module.actor, actor)):
        for p, q in zip(mine.parameters(), ref.parameters()):
            np.testing.assert_allclose(p.detach().numpy(), q.detach().numpy(), atol=1e-5)
    for online, old_t, new_t in ((critic, t_critic, module.target_critic), (actor, t_actor, module.target_actor)):
        for o, t0, t1 in zip(online.parameters(), old_t.parameters(), new_t.parameters()):
            np.testing.assert_allclose(t1.detach().numpy(), (0.2 * o + 0.8 * t0).detach().numpy(), atol=1e-5)
