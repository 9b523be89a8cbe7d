"""CrossQ's and DroQ's losses and updates, on the flat-replay learner base.

Per critic update, on a batch of B transitions (s, a, r, s', terminated), alpha = exp(log
alpha) held fixed:

    a', logp'  = pi(s')  sampled, pi's batch renorm on its running statistics
    CrossQ (no target networks), the critics' batch renorm on batch statistics:
        [Q(s, a); Q(s', a')] = Q([[s, a], [s', a']])      one pass over 2B rows
    DroQ (target_networks):
        Q(s, a) = Q(s, a);  Q(s', a') = Q_target(s', a')   (dropout on in both)
    y      = r + gamma (1 - terminated) (min_k Q_k(s', a') - alpha logp')   (no gradient)
    L_Q    = 1/2 sum_k mean_B (Q_k(s, a) - y)^2                            critic step
    DroQ:  Q_target <- tau Q + (1 - tau) Q_target
    every policy_delay-th critic update:
        a~, logp = pi(s) reparametrised, pi's batch renorm on batch statistics
        L_pi     = mean(alpha logp - min_k Q_k(s, a~))  critics' batch renorm on running
                   statistics, critics held fixed                          policy step
        L_alpha  = -mean(log alpha (logp + target_entropy))                temperature step

the update of sb3-contrib's ``CrossQ.train`` (and the CrossQ authors' sbx), with SAC's
actor. The critic steps before the policy's loss is taken (the policy sees the updated
critic), as there. The policy's samples draw from the learner's own seeded generator, not
torch's global one. Each optimizer is a fused Adam: the critics' and the policy's with
``adam_beta1``/``adam_beta2`` (CrossQ: 0.5, 0.999), the temperature's with Adam's defaults
(as sb3-contrib's).

The loop around it (numpy to torch, the non-finite check, the update count) is
algos.flat_replay_learner's; ``train_on_batches`` is the update.
"""
from __future__ import annotations

import math
from typing import Dict

from ray.rllib.core.learner.torch.torch_learner import TorchLearner
from ray.rllib.core.rl_module.apis import TargetNetworkAPI
from ray.rllib.utils.annotations import override
from ray.rllib.utils.framework import try_import_torch
from ray.rllib.utils.numpy import MAX_LOG_NN_OUTPUT, MIN_LOG_NN_OUTPUT
from ray.rllib.utils.typing import ModuleID

from algos.crossq.crossq_rl_module import set_batch_renorm_training
from algos.flat_replay_learner import FlatReplayLearner, PolyakUpdate, fused_adam, set_decayed_lr

torch, nn = try_import_torch()

CRITIC_OPTIMIZER = "critic"
ACTOR_OPTIMIZER = "actor"
ALPHA_OPTIMIZER = "alpha"
#: The learner's random stream for the policy's samples (FlatReplayLearner.seeded_generator).
_SAMPLE_STREAM = 0xC2
_HALF_LOG_2PI = 0.5 * math.log(2.0 * math.pi)


def squashed_gaussian_sample(logits, generator=None):
    """A reparametrised sample of the tanh-squashed Gaussian with ``logits`` = (mean, log
    std) and its log-probability: RLlib's TorchSquashedGaussian (its log-std clip and its
    stable tanh Jacobian, Haarnoja et al. 2018 appendix C), drawn from ``generator``."""
    mean, log_std = logits.chunk(2, dim=-1)
    log_std = log_std.clamp(MIN_LOG_NN_OUTPUT, MAX_LOG_NN_OUTPUT)
    eps = torch.randn(mean.shape, generator=generator, device=mean.device, dtype=mean.dtype)
    u = mean + log_std.exp() * eps
    logp = (-0.5 * eps.square() - log_std - _HALF_LOG_2PI).sum(-1)
    logp = logp - (2.0 * (math.log(2.0) - u - nn.functional.softplus(-2.0 * u))).sum(-1)
    return torch.tanh(u), logp


def critic_loss(q_pred, target):
    """1/2 sum over the Q nets of the mean squared TD error (q_pred (B, K), target (B,))."""
    return 0.5 * (q_pred - target.unsqueeze(-1)).square().mean(0).sum()


def td_target(rewards, terminateds, q_next, logp_next, *, gamma: float, alpha):
    """y = r + gamma (1 - terminated) (min_k Q_k(s', a') - alpha logp'), detached."""
    soft_next = q_next.min(dim=-1).values - alpha * logp_next
    return (rewards + gamma * (1.0 - terminateds) * soft_next).detach()


class CrossQTorchLearner(FlatReplayLearner):
    """CrossQ's update (DroQ's with ``target_networks``) on the flat replay buffer's batches."""

    ALGORITHM = "CrossQ"
    NON_FINITE_FIX = "lower actor_lr / critic_lr, or grad_clip set"

    @override(TorchLearner)
    def build(self) -> None:
        super().build()
        self.module.foreach_module(
            lambda mid, mod: mod.make_target_networks()
            if isinstance(mod, TargetNetworkAPI) else None)
        #: Critic updates so far: the policy and the temperature step every policy_delay-th.
        self._num_critic_updates = 0
        #: Target-network updates so far (DroQ; CrossQ has none).
        self.num_target_updates = 0
        self._generator = self.seeded_generator(_SAMPLE_STREAM)

    @override(TorchLearner)
    def configure_optimizers_for_module(self, module_id: ModuleID, config=None) -> None:
        module = self._module[module_id]
        betas = (float(config.adam_beta1), float(config.adam_beta2))
        for name, params, lr, kwargs in (
            (CRITIC_OPTIMIZER, list(module.critic.parameters()), config.critic_lr,
             {"betas": betas}),
            (ACTOR_OPTIMIZER, list(module.pi.parameters()), config.actor_lr, {"betas": betas}),
            (ALPHA_OPTIMIZER, [module.log_alpha], config.alpha_lr, {}),
        ):
            self.register_optimizer(module_id=module_id, optimizer_name=name,
                                    optimizer=fused_adam(params, **kwargs), params=params,
                                    lr_or_lr_schedule=lr)

    def target_entropy(self, module) -> float:
        target = self.config.target_entropy
        return -float(module.action_space.shape[0]) if target == "auto" else float(target)

    def train_on_batches(self, module_id, batches, sampled_lifetime: int) -> Dict[str, float]:
        """Run ``U`` sequential updates (batches shaped (U, B, ...)); their mean losses."""
        module = self._module[module_id].unwrapped()
        config = self.config.get_config_for_module(module_id)
        module.train()  # dropout on; the batch-renorm layers are switched below
        critic, pi = module.critic, module.pi
        critic_opt = self.get_optimizer(module_id, CRITIC_OPTIMIZER)
        actor_opt = self.get_optimizer(module_id, ACTOR_OPTIMIZER)
        alpha_opt = self.get_optimizer(module_id, ALPHA_OPTIMIZER)
        critic_params = list(critic.parameters())
        actor_params = list(pi.parameters())
        clip = config.grad_clip
        gamma, tau = float(config.gamma), float(config.tau)
        delay = max(int(config.policy_delay), 1)
        targets = module.uses_target_networks
        # The soft update's tensors, gathered once for this chunk (algos.flat_replay_learner).
        soft_update = PolyakUpdate(module.get_target_network_pairs()) if targets else None
        average_tau = float(config.policy_average_tau)
        average_update = (PolyakUpdate([(pi, module.average_pi)])
                          if module.average_pi is not None and average_tau > 0 else None)
        target_entropy = self.target_entropy(module)
        set_decayed_lr((critic_opt, config.critic_lr), (actor_opt, config.actor_lr),
                       sampled_lifetime=sampled_lifetime,
                       decay_env_steps=int(config.lr_decay_env_steps),
                       final_fraction=float(config.lr_final_fraction))
        log_alpha = module.log_alpha
        gen = self._generator
        t = batches
        n_updates = int(t["obs"].shape[0])
        dev = self._device
        sums = torch.zeros(3, device=dev)        # critic loss, Q(s, a), alpha
        actor_sums = torch.zeros(2, device=dev)  # policy loss, temperature loss
        n_actor = 0
        for i in range(n_updates):
            obs, act, nobs = t["obs"][i], t["actions"][i], t["next_obs"][i]
            alpha = log_alpha.detach().exp()
            with torch.no_grad():
                set_batch_renorm_training(pi, False)
                next_act, next_logp = squashed_gaussian_sample(pi(nobs), gen)
            if targets:
                with torch.no_grad():
                    q_next = module.target_critic(nobs, next_act)
                q = critic(obs, act)
            else:
                # The joint pass: one batch-renorm call per layer over [s; s'] and [a; a'].
                set_batch_renorm_training(critic, True)
                q_all = critic(torch.cat([obs, nobs]), torch.cat([act, next_act]))
                q, q_next = q_all[: obs.shape[0]], q_all[obs.shape[0]:].detach()
            y = td_target(t["rewards"][i], t["terminateds"][i], q_next, next_logp,
                          gamma=gamma, alpha=alpha)
            lq = critic_loss(q, y)
            critic_opt.zero_grad(set_to_none=True)
            lq.backward()
            if clip:
                torch.nn.utils.clip_grad_norm_(critic_params, clip, foreach=True)
            critic_opt.step()
            if targets:
                soft_update(tau)
                self.num_target_updates += 1
            sums += torch.stack([lq.detach(), q.detach().mean(), alpha])
            self._num_critic_updates += 1
            if self._num_critic_updates % delay:
                continue

            set_batch_renorm_training(pi, True)
            act_pi, logp = squashed_gaussian_sample(pi(obs), gen)
            set_batch_renorm_training(critic, False)
            q_pi = critic(obs, act_pi).min(dim=-1).values
            lpi = (alpha * logp - q_pi).mean()
            # Only the policy's parameters receive this gradient: the critics stay as they are.
            grads = torch.autograd.grad(lpi, actor_params)
            for p, g in zip(actor_params, grads):
                p.grad = g
            if clip:
                torch.nn.utils.clip_grad_norm_(actor_params, clip, foreach=True)
            actor_opt.step()
            if average_update is not None:
                average_update(average_tau)  # the averaged policy (policy_average_tau)
            lalpha = -(log_alpha * (logp.detach() + target_entropy)).mean()
            alpha_opt.zero_grad(set_to_none=True)
            lalpha.backward()
            alpha_opt.step()
            actor_sums += torch.stack([lpi.detach(), lalpha.detach()])
            n_actor += 1
        module.train()  # every batch-renorm layer back in training mode
        n = max(n_updates, 1)
        critic_mean = (sums / n).tolist()
        actor_mean = (actor_sums / max(n_actor, 1)).tolist()
        return {"qf_loss": critic_mean[0], "qf_mean": critic_mean[1],
                "alpha_value": critic_mean[2], "policy_loss": actor_mean[0],
                "alpha_loss": actor_mean[1], "num_actor_updates": n_actor}
