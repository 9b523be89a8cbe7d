"""CrossQ's and DroQ's networks (algos.crossq.crossq_rl_module): the layer layouts, no target
networks in CrossQ, dropout only in training mode, batch renorm's modes on the env runners,
and the deterministic action."""
import gymnasium as gym
import numpy as np
import pytest
import torch

from algos.crossq import CrossQConfig, make_config
from algos.crossq.batch_renorm import BatchRenorm1d
from algos.crossq.crossq_rl_module import set_batch_renorm_training
from algos.crossq.droq import make_config as droq_config

OBS = gym.spaces.Box(-1, 1, (5,), np.float32)
ACT = gym.spaces.Box(-1, 1, (2,), np.float32)


def _module(config: CrossQConfig, inference_only=False):
    spec = config.get_rl_module_spec(env=None, spaces={"default_policy": (OBS, ACT)})
    spec.inference_only = inference_only
    module = spec.build()
    module.make_target_networks()
    return module


def _kinds(seq):
    return [type(layer).__name__ for layer in seq]


def test_crossq_renormalises_before_every_dense_layer_and_has_no_target_networks():
    module = _module(make_config(actor_hiddens=[8, 8], critic_hiddens=[16, 16]))
    for q in (module.critic.q1, module.critic.q2):
        assert _kinds(q) == ["BatchRenorm1d", "Linear", "ReLU", "BatchRenorm1d", "Linear", "ReLU",
                             "BatchRenorm1d", "Linear"]
        assert q[0].num_features == 5 + 2 and q[-1].out_features == 1
    assert _kinds(module.pi) == ["BatchRenorm1d", "Linear", "ReLU", "BatchRenorm1d", "Linear",
                                 "ReLU", "BatchRenorm1d", "Linear"]
    assert module.pi[-1].out_features == 2 * 2  # mean and log std
    brn = module.critic.q1[0]
    assert (brn.momentum, brn.eps, brn.warmup_steps) == (0.01, 1e-3, 100_000)
    # No target networks: no copy, no pair to update, nothing "target" in the state.
    assert module.get_target_network_pairs() == []
    assert not hasattr(module, "target_critic")
    assert not any("target" in k for k in module.state_dict())


def test_droq_has_dropout_and_layer_norm_and_frozen_target_critics():
    module = _module(droq_config(actor_hiddens=[8], critic_hiddens=[16, 16]))
    assert _kinds(module.critic.q1) == ["Linear", "Dropout", "LayerNorm", "ReLU", "Linear",
                                        "Dropout", "LayerNorm", "ReLU", "Linear"]
    assert module.critic.q1[1].p == 0.01
    assert _kinds(module.pi) == ["Linear", "ReLU", "Linear"]
    ((online, target),) = module.get_target_network_pairs()
    assert online is module.critic and target is module.target_critic
    assert not any(p.requires_grad for p in target.parameters())
    for a, b in zip(online.parameters(), target.parameters()):
        assert torch.equal(a, b)


def test_dropout_acts_only_in_training_mode():
    module = _module(make_config(batch_renorm=False, actor_batch_renorm=False,
                                 critic_dropout=0.5, critic_hiddens=[64]))
    obs, act = torch.randn(32, 5), torch.rand(32, 2) * 2 - 1
    module.train()
    assert not torch.equal(module.critic(obs, act), module.critic(obs, act))
    module.eval()
    assert torch.equal(module.critic(obs, act), module.critic(obs, act))
    # The batch-renorm switch leaves dropout alone (CrossQ's actor-loss pass keeps DroQ's
    # dropout on).
    module.train()
    set_batch_renorm_training(module.critic, False)
    assert module.critic.q1[1].training
    assert not torch.equal(module.critic(obs, act), module.critic(obs, act))


def test_the_env_runners_pass_uses_running_statistics_and_changes_none():
    module = _module(make_config(actor_hiddens=[8], critic_hiddens=[8]), inference_only=True)
    assert not hasattr(module, "critic") and not hasattr(module, "log_alpha")
    brns = [m for m in module.pi if isinstance(m, BatchRenorm1d)]
    with torch.no_grad():
        brns[0].running_mean.fill_(0.5)
        brns[0].running_var.fill_(4.0)
    before = {k: v.clone() for k, v in module.state_dict().items()}
    module.train()  # as a freshly built module is; forward_* switch to eval themselves
    obs = torch.ones(1, 5)  # one row: batch statistics would be undefined
    out = module.forward_exploration({"obs": obs})
    module.forward_inference({"obs": obs})
    assert module.training
    for k, v in module.state_dict().items():
        assert torch.equal(v, before[k]), k
    x = (obs - 0.5) / torch.sqrt(torch.tensor(4.0 + 1e-3))  # the first layer, by hand
    module.eval()
    with torch.no_grad():
        assert torch.allclose(out["action_dist_inputs"], module.pi(obs))
        assert torch.allclose(brns[0](obs), x)
    # The inference-only state is the policy's, batch renorm's statistics included.
    full = _module(make_config(actor_hiddens=[8], critic_hiddens=[8]))
    keys = set(full.get_state(inference_only=True))
    assert keys == set(module.state_dict()) and "pi.0.running_var" in keys


def test_the_deterministic_action_is_the_squashed_mean():
    module = _module(make_config(actor_batch_renorm=False, actor_hiddens=[8]))
    obs = torch.randn(3, 5, generator=torch.Generator().manual_seed(0))
    logits = module.forward_inference({"obs": obs})["action_dist_inputs"]
    dist = module.get_inference_action_dist_cls().from_logits(logits)
    np.testing.assert_allclose(dist.to_deterministic().sample().numpy(),
                               torch.tanh(logits[:, :2]).numpy(), atol=1e-6)  # via [-1, 1]
    assert module.log_alpha.item() == pytest.approx(0.0)  # log of initial_alpha 1


@pytest.mark.parametrize("algorithm", ["crossq", "ddpg"])
def test_online_policy_tests_the_online_net_where_the_tested_one_is_an_average(algorithm):
    """gustrun.evaluate.online_policy (checkpoint.test_online_policy): inside it the
    deterministic policy, and the TorchScript net traced from it, is the online policy; after
    it, the average again. A module without an average is left as it is."""
    from gustrun.evaluate import deterministic_policy, has_averaged_policy, online_policy
    from gustrun.test_workers import policy_of, scripted_policy_bytes

    if algorithm == "crossq":
        module = _module(make_config(actor_hiddens=[8], critic_hiddens=[8], policy_average_tau=0.01))
        online = module.pi
    else:
        from algos.ddpg import make_config as ddpg_config

        module = _module(ddpg_config(actor_hiddens=[8], critic_hiddens=[8], policy_average_tau=0.01))
        online = module.actor
    module.eval()
    with torch.no_grad():
        for p in online.parameters():  # the online net moves away from its average
            p.add_(0.5)
    obs = torch.randn(4, 5, generator=torch.Generator().manual_seed(1))
    net = deterministic_policy(module)

    def policy(x):
        with torch.no_grad():
            return net(x)

    averaged = policy(obs)
    assert has_averaged_policy(module)
    with online_policy(module):
        moved = policy(obs)
        traced = policy_of(scripted_policy_bytes(module, 5))(obs[0].numpy())
    assert not torch.allclose(averaged, moved)
    np.testing.assert_allclose(traced, moved[0].numpy(), atol=1e-5)
    assert torch.allclose(policy(obs), averaged)  # the average again after it
    plain = _module(make_config(actor_hiddens=[8], critic_hiddens=[8]))
    plain.eval()
    with torch.no_grad():
        before = deterministic_policy(plain)(obs)
        assert not has_averaged_policy(plain)
        with online_policy(plain):
            assert torch.allclose(deterministic_policy(plain)(obs), before)
