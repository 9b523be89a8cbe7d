"""DDPG losses and updates (paper Algorithm 2, lines 16-20) as an RLlib TorchLearner.

Per update, on a batch of K transitions (s, a, r, s', terminated):

    y      = r + gamma (1 - terminated) Q'(s', mu'(s'))        (no gradient; truncation is
                                                                not termination)
    L_Q    = 1/K sum (y - Q(s, a))^2                           critic step (critic params)
    L_mu   = -1/K sum Q(s, mu(s))                              actor step (actor params
                                                                only: the critic is frozen)
    theta' <- tau theta + (1 - tau) theta'                     soft targets, both nets

The critic is stepped first and the actor's loss uses the updated critic (the order of
Algorithm 2 and of Lillicrap et al.). Each network has its own Adam optimizer, learning
rate and L2 weight decay (MathWorks: L2 2e-4 critic, 1e-5 actor), and its gradient is
clipped to global norm ``grad_clip`` (MathWorks' GradientThreshold 1).

Two ways in:
- ``update_from_arrays`` (what the DDPG Algorithm calls): many updates in one call on
  numpy batches sampled from the flat replay buffer, moved to torch once, with none of
  RLlib's per-update batch / connector / metrics machinery. This is where the speed is.
- RLlib's generic ``Learner.update(batch=...)`` path also works (``compute_loss_for_module``
  + per-optimizer ``compute_gradients``), computing both losses from one forward pass; it is
  kept so the Learner behaves like any RLlib Learner, not used by the DDPG Algorithm.
"""
from __future__ import annotations

from typing import Any, Dict

import numpy as np

from ray.rllib.core.columns import Columns
from ray.rllib.core.learner.learner import POLICY_LOSS_KEY
from ray.rllib.core.learner.torch.torch_learner import TorchLearner
from ray.rllib.core.rl_module.apis import TargetNetworkAPI
from ray.rllib.utils.annotations import override
from ray.rllib.utils.framework import try_import_torch
from ray.rllib.utils.metrics import ALL_MODULES
from ray.rllib.utils.typing import ModuleID, ParamDict, TensorType

from algos.ddpg.ddpg_rl_module import QF_PREDS

torch, nn = try_import_torch()

QF_LOSS_KEY = "qf_loss"
QF_MEAN_KEY = "qf_mean"
ACTOR_OPTIMIZER = "actor"
CRITIC_OPTIMIZER = "critic"


# --- the losses, as plain functions (tested against hand-computed values) -------------------
def td_target(rewards, terminateds, q_target_next, gamma: float):
    """y = r + gamma (1 - terminated) Q'(s', mu'(s')), detached."""
    return (rewards + gamma * (1.0 - terminateds) * q_target_next).detach()


def critic_loss(q_pred, target):
    """Mean squared TD error (Algorithm 2, line 18)."""
    return torch.mean((target - q_pred) ** 2)


def actor_loss(q_of_policy_action):
    """Minus the mean critic value of the policy's actions (Algorithm 2, line 19)."""
    return -torch.mean(q_of_policy_action)


@torch.no_grad()
def soft_update(online: nn.Module, target: nn.Module, tau: float) -> None:
    """target <- tau online + (1 - tau) target, for every parameter (line 20)."""
    t = list(target.parameters())
    torch._foreach_lerp_(t, list(online.parameters()), tau)


class DDPGTorchLearner(TorchLearner):
    @override(TorchLearner)
    def build(self) -> None:
        super().build()
        self.module.foreach_module(
            lambda mid, mod: mod.make_target_networks()
            if isinstance(mod, TargetNetworkAPI)
            else None
        )
        self._temp_losses: Dict[Any, TensorType] = {}

    @override(TorchLearner)
    def configure_optimizers_for_module(self, module_id: ModuleID, config=None) -> None:
        module = self._module[module_id]
        for name, net, lr, wd in (
            (CRITIC_OPTIMIZER, module.critic, config.critic_lr, config.critic_weight_decay),
            (ACTOR_OPTIMIZER, module.actor, config.actor_lr, config.actor_weight_decay),
        ):
            params = self.get_parameters(net)
            self.register_optimizer(
                module_id=module_id,
                optimizer_name=name,
                optimizer=torch.optim.Adam(params, weight_decay=wd),
                params=params,
                lr_or_lr_schedule=lr,
            )

    # --- fast path ----------------------------------------------------------------------
    def update_from_arrays(self, arrays: Dict[str, np.ndarray], module_id: ModuleID = None) -> Dict[str, float]:
        """Run ``U`` sequential DDPG updates on arrays shaped (U, batch, ...).

        Keys: obs, actions, rewards, next_obs, terminateds. Returns the mean losses.
        """
        from ray.rllib.core import DEFAULT_MODULE_ID

        module_id = module_id or DEFAULT_MODULE_ID
        module = self._module[module_id].unwrapped()
        config = self.config.get_config_for_module(module_id)
        critic_opt = self.get_optimizer(module_id, CRITIC_OPTIMIZER)
        actor_opt = self.get_optimizer(module_id, ACTOR_OPTIMIZER)
        dev = self._device
        t = {k: torch.from_numpy(np.ascontiguousarray(v)).to(dev) for k, v in arrays.items()}
        n_updates = t["obs"].shape[0]
        stats = torch.zeros(3, device=dev)
        critic_params = list(module.critic.parameters())
        actor_params = list(module.actor.parameters())
        clip = config.grad_clip
        gamma, tau = config.gamma, config.tau
        for i in range(n_updates):
            obs, act, nobs = t["obs"][i], t["actions"][i], t["next_obs"][i]
            with torch.no_grad():
                q_next = module.target_critic(nobs, module.target_actor(nobs))
                y = td_target(t["rewards"][i], t["terminateds"][i], q_next, gamma)
            q = module.critic(obs, act)
            lq = critic_loss(q, y)
            critic_opt.zero_grad(set_to_none=True)
            lq.backward()
            if clip:
                torch.nn.utils.clip_grad_norm_(critic_params, clip, foreach=True)
            critic_opt.step()

            # Policy gradient through the (just updated) critic, held fixed: only the
            # actor's parameters receive gradients.
            lmu = actor_loss(module.critic(obs, module.actor(obs)))
            grads = torch.autograd.grad(lmu, actor_params)
            for p, g in zip(actor_params, grads):
                p.grad = g
            if clip:
                torch.nn.utils.clip_grad_norm_(actor_params, clip, foreach=True)
            actor_opt.step()

            soft_update(module.actor, module.target_actor, tau)
            soft_update(module.critic, module.target_critic, tau)
            stats += torch.stack([lq.detach(), lmu.detach(), q.detach().mean()])
        stats = (stats / max(n_updates, 1)).tolist()
        return {
            QF_LOSS_KEY: stats[0],
            POLICY_LOSS_KEY: stats[1],
            QF_MEAN_KEY: stats[2],
            "num_updates": n_updates,
        }

    # --- RLlib's generic path -----------------------------------------------------------
    @override(TorchLearner)
    def compute_loss_for_module(
        self, *, module_id: ModuleID, config, batch: Dict[str, Any], fwd_out: Dict[str, TensorType]
    ) -> TensorType:
        module = self._module[module_id].unwrapped()
        with torch.no_grad():
            q_next = module.forward_target(batch)["q_target_next"]
        y = td_target(
            batch[Columns.REWARDS].float(), batch[Columns.TERMINATEDS].float(), q_next, config.gamma
        )
        lq = critic_loss(fwd_out[QF_PREDS], y)
        lmu = actor_loss(module.critic(batch[Columns.OBS], fwd_out[Columns.ACTIONS]))
        self._temp_losses[(module_id, CRITIC_OPTIMIZER)] = lq
        self._temp_losses[(module_id, ACTOR_OPTIMIZER)] = lmu
        self.metrics.log_dict(
            {QF_LOSS_KEY: lq, POLICY_LOSS_KEY: lmu, QF_MEAN_KEY: fwd_out[QF_PREDS].mean()},
            key=module_id,
            window=1,
        )
        return lq + lmu

    @override(TorchLearner)
    def compute_gradients(self, loss_per_module, **kwargs) -> ParamDict:
        grads = {}
        for module_id in set(loss_per_module.keys()) - {ALL_MODULES}:
            for optim_name, optim in self.get_optimizers_for_module(module_id):
                # autograd.grad, not backward(): the actor loss must not leave gradients
                # in the critic's parameters (the critic is frozen for the policy step).
                params = self.filter_param_dict_for_optimizer(self._params, optim)
                loss = self._temp_losses.pop((module_id, optim_name))
                values = torch.autograd.grad(loss, list(params.values()), retain_graph=True)
                grads.update(zip(params.keys(), values))
        return grads

    @override(TorchLearner)
    def after_gradient_based_update(self, *, timesteps: Dict[str, Any]) -> None:
        super().after_gradient_based_update(timesteps=timesteps)
        for module_id, module in self.module._rl_modules.items():
            config = self.config.get_config_for_module(module_id)
            for online, target in module.unwrapped().get_target_network_pairs():
                soft_update(online, target, config.tau)
