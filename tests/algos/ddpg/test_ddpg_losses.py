"""DDPG losses, the update order and soft target updates against hand-computed values."""
import copy

import numpy as np
import pytest
import torch

from algos.ddpg.ddpg_learner import actor_loss, critic_loss, td_target
from algos.flat_replay_learner import polyak_update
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


@pytest.mark.parametrize("rounding", ["lerp", "rllib"])
def test_soft_update_hand_values(rounding):
    online, target = torch.nn.Linear(2, 1), torch.nn.Linear(2, 1)
    with torch.no_grad():
        online.weight[:] = torch.tensor([[1.0, 2.0]])
        online.bias[:] = 4.0
        target.weight[:] = torch.tensor([[0.0, -2.0]])
        target.bias[:] = 0.0
    polyak_update([(online, target)], 0.25, rounding=rounding)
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


# ---------------------------------------------------------------- TD3's three switches --
def _td3_learner(**settings):
    import gymnasium as gym
    from algos.ddpg import make_config

    config = make_config(
        actor_hiddens=[3], critic_hiddens=[3], actor_lr=0.1, critic_lr=0.05, gamma=0.9, tau=0.2,
        actor_weight_decay=0.0, critic_weight_decay=0.0, grad_clip=None, train_batch_size=2,
        **settings,
    ).environment(
        observation_space=gym.spaces.Box(-1, 1, (2,), np.float32),
        action_space=gym.spaces.Box(-1, 1, (1,), np.float32),
    )
    learner = config.build_learner()
    return learner, learner.module["default_policy"].unwrapped()


def _batch(n_updates=1):
    rng = np.random.default_rng(3)
    return {
        "obs": rng.uniform(-1, 1, (n_updates, 2, 2)).astype(np.float32),
        "actions": rng.uniform(-1, 1, (n_updates, 2, 1)).astype(np.float32),
        "rewards": rng.uniform(-1, 1, (n_updates, 2)).astype(np.float32),
        "next_obs": rng.uniform(-1, 1, (n_updates, 2, 2)).astype(np.float32),
        "terminateds": np.zeros((n_updates, 2), np.float32),
    }


def test_twin_q_target_is_the_minimum_of_the_two_target_critics_and_both_critics_learn():
    learner, module = _td3_learner(twin_q=True)
    assert module.twin_q and hasattr(module, "critic2") and hasattr(module, "target_critic2")
    # Make the second target critic clearly lower, so the min must pick it.
    with torch.no_grad():
        module.target_critic2.out.bias -= 5.0
    c1, c2 = copy.deepcopy(module.critic), copy.deepcopy(module.critic2)
    t_actor, t1, t2 = (copy.deepcopy(m) for m in (module.target_actor, module.target_critic,
                                                    module.target_critic2))
    batch = _batch()
    out = learner.update_from_arrays(batch)
    tb = {k: torch.from_numpy(v[0]) for k, v in batch.items()}
    with torch.no_grad():
        a2 = t_actor(tb["next_obs"])
        q_min = torch.minimum(t1(tb["next_obs"], a2), t2(tb["next_obs"], a2))
        assert torch.all(q_min == t2(tb["next_obs"], a2))
        y = tb["rewards"] + 0.9 * q_min
    expected = ((c1(tb["obs"], tb["actions"]) - y) ** 2).mean() + ((c2(tb["obs"], tb["actions"]) - y) ** 2).mean()
    assert out["qf_loss"] == pytest.approx(expected.item(), rel=1e-5)
    for before, after in ((c1, module.critic), (c2, module.critic2)):
        assert not torch.equal(before.out.weight, after.out.weight)


def test_policy_delay_steps_the_actor_and_targets_only_every_second_update():
    learner, module = _td3_learner(twin_q=True, policy_delay=2)
    actor0 = copy.deepcopy(module.actor.state_dict())
    target0 = copy.deepcopy(module.target_critic.state_dict())
    out = learner.update_from_arrays(_batch(1))
    assert out["num_actor_updates"] == 0
    for k, v in module.actor.state_dict().items():
        assert torch.equal(v, actor0[k]), k
    for k, v in module.target_critic.state_dict().items():
        assert torch.equal(v, target0[k]), k
    out = learner.update_from_arrays(_batch(1))
    assert out["num_actor_updates"] == 1
    assert not torch.equal(module.actor.state_dict()["net.0.weight"], actor0["net.0.weight"])
    out = learner.update_from_arrays(_batch(4))
    assert out["num_updates"] == 4 and out["num_actor_updates"] == 2


def test_target_policy_noise_is_clipped_and_changes_the_target():
    # Noise of std 10 clipped at 0.5: the target action is clamp(mu'(s') + clip(eps, +-0.5),
    # -1, 1). The learner's noise generator is replayed from its state before the update, so
    # the expected loss is exact whatever the (unseeded) generator draws; an unclipped or
    # unapplied noise gives another loss.
    plain, m_plain = _td3_learner()
    noisy, m_noisy = _td3_learner(target_policy_noise=10.0, target_noise_clip=0.5)
    with torch.no_grad():  # a target critic that surely depends on the action: Q ~ 5 a
        for m in (m_plain.target_critic,):
            m.action_stream.weight.fill_(5.0)
            m.action_stream.bias.fill_(10.0)
            m.out.weight.fill_(1.0)
    m_noisy.load_state_dict(m_plain.state_dict())
    critic, t_actor, t_critic = (copy.deepcopy(m) for m in (m_noisy.critic, m_noisy.target_actor,
                                                            m_noisy.target_critic))
    replay = torch.Generator()
    replay.set_state(noisy._noise_generator.get_state())
    batch = _batch()
    lq_plain = plain.update_from_arrays(batch)["qf_loss"]
    lq_noisy = noisy.update_from_arrays(batch)["qf_loss"]
    assert lq_noisy != pytest.approx(lq_plain, rel=1e-6)
    tb = {k: torch.from_numpy(v[0]) for k, v in batch.items()}

    def loss(eps):
        with torch.no_grad():
            a2 = (t_actor(tb["next_obs"]) + eps).clamp(-1, 1)
            y = tb["rewards"] + 0.9 * t_critic(tb["next_obs"], a2)
            return ((critic(tb["obs"], tb["actions"]) - y) ** 2).mean().item()

    raw = torch.randn((2, 1), generator=replay) * 10.0
    assert lq_noisy == pytest.approx(loss(raw.clamp(-0.5, 0.5)), rel=1e-5)
    with torch.no_grad():
        mu = t_actor(tb["next_obs"])
    if not torch.equal((mu + raw).clamp(-1, 1), (mu + raw.clamp(-0.5, 0.5)).clamp(-1, 1)):
        # where the clip changes the target action, the unclipped noise gives another loss
        assert lq_noisy != pytest.approx(loss(raw), rel=1e-6)
    from algos.ddpg import make_config
    with pytest.raises(ValueError, match="policy_delay"):
        make_config(policy_delay=0).validate()
    with pytest.raises(ValueError, match="target_policy_noise"):
        make_config(target_policy_noise=-0.1).validate()
    with pytest.raises(ValueError, match="exploration_noise"):
        make_config(exploration_noise="pink").validate()


def test_a_non_finite_loss_stops_with_one_line_naming_the_update_and_the_last_good_losses():
    learner, module = _td3_learner()
    learner.update_from_arrays(_batch(2))  # finite: remembered
    bad = _batch(1)
    bad["rewards"][0, 0] = np.nan
    with pytest.raises(FloatingPointError, match=r"DDPG update 3-3: non-finite loss .*last finite losses \{'qf_loss'"):
        learner.update_from_arrays(bad)
