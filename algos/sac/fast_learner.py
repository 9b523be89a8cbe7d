"""RLlib's SAC update, computed without RLlib's per-update machinery (issue 12).

RLlib's ``SACTorchLearner`` builds one graph per update and backpropagates it three times
(``retain_graph=True``, once per optimizer: critic, twin critic, policy) and logs a dozen
tensors per update. :meth:`GustSACTorchLearner.train_on_batches` runs the same update
(same module, same optimizers and learning rates, the same losses as
``SACTorchLearner._compute_loss_for_module_continuous``, the same per-optimizer gradient
clipping and target updates) on numpy batches for many updates in one call, with one
backward per loss on its own graph:

    alpha    = exp(log_alpha)
    a~, logp = pi(s).rsample_and_logp()          a'~, logp' = pi(s').sample_and_logp()
    y        = r + gamma (1 - terminated) (min Q'(s', a'~) - alpha logp')   (no gradient)
    L_Q      = mean huber(Q1(s, a), y), and the same for Q2 (each its own Adam)
    L_pi     = mean(alpha logp - min Q(s, a~))   (critics held fixed)
    L_alpha  = -mean(log_alpha (logp + target_entropy))
    targets  <- tau online + (1 - tau) targets

The random draws come in RLlib's order (a~ first, then a'~), so from the same torch seed
and state one update gives the same parameters as RLlib's ``Learner.update`` (tested).

RLlib's per-update ``after_gradient_based_update`` (the target update through state dicts,
and per optimizer a learning-rate schedule step and a metric) took 2.5 ms of a 15.7 ms SAC
update here (cProfile). The fast path does the same per call: the Polyak update in RLlib's
arithmetic with ``torch._foreach`` ops, on the schedule of ``target_network_update_freq``,
and the schedules and metrics once (every update of a call has the same env-step count, so
the schedules give the same learning rate for each).
"""
from __future__ import annotations

from typing import Dict


from ray.rllib.algorithms.sac.torch.sac_torch_learner import SACTorchLearner
from ray.rllib.core.columns import Columns
from ray.rllib.core.models.base import ENCODER_OUT
from ray.rllib.utils.framework import try_import_torch
from ray.rllib.core.learner.torch.torch_learner import TorchLearner
from ray.rllib.utils.metrics import (LAST_TARGET_UPDATE_TS, NUM_ENV_STEPS_SAMPLED_LIFETIME,
                                     NUM_TARGET_UPDATES)
from ray.rllib.utils.torch_utils import clip_gradients

from algos.flat_replay_learner import FlatReplayLearner, fused_adam, polyak_update

torch, nn = try_import_torch()


def _huber(pred, target):
    """RLlib's SAC critic loss (HuberLoss, delta 1, mean; its batch weights are all 1 here)."""
    return torch.nn.functional.huber_loss(pred, target, reduction="mean", delta=1.0)


class GustSACTorchLearner(SACTorchLearner, FlatReplayLearner):
    """SACTorchLearner plus the flat-replay fast path (algos.flat_replay_learner: its
    ``update_from_arrays``, with :meth:`train_on_batches` the update), with fused Adam
    optimizers (RLlib's four: qf, qf_twin, policy, alpha; same settings). RLlib's own
    ``Learner.update`` path (``flat_replay: false``) is SACTorchLearner's, unchanged."""

    ALGORITHM = "SAC"
    NON_FINITE_FIX = "lower actor_lr / critic_lr / alpha_lr or grad_clip set"

    def configure_optimizers_for_module(self, module_id, config=None) -> None:
        module = self._module[module_id]
        groups = [("qf", self.get_parameters(module.qf_encoder) + self.get_parameters(module.qf),
                   config.critic_lr)]
        if config.twin_q:
            groups.append(("qf_twin", self.get_parameters(module.qf_twin_encoder)
                           + self.get_parameters(module.qf_twin), config.critic_lr))
        groups.append(("policy", self.get_parameters(module.pi_encoder)
                       + self.get_parameters(module.pi), config.actor_lr))
        groups.append(("alpha", [self.curr_log_alpha[module_id]], config.alpha_lr))
        for name, params, lr in groups:
            # eps 1e-7: RLlib's SAC optimizers'.
            self.register_optimizer(module_id=module_id, optimizer_name=name,
                                    optimizer=fused_adam(params, eps=1e-7), params=params,
                                    lr_or_lr_schedule=lr)

    def _clip(self, params, config) -> None:
        if config.grad_clip:
            clip_gradients({i: p.grad for i, p in enumerate(params) if p.grad is not None},
                           grad_clip=config.grad_clip, grad_clip_by=config.grad_clip_by)

    def train_on_batches(self, module_id, batches, sampled_lifetime: int) -> Dict[str, float]:
        """Run ``U`` sequential SAC updates on batches shaped (U, batch, ...); the mean
        losses, alpha and Q."""
        mid = module_id
        module = self._module[mid].unwrapped()
        config = self.config.get_config_for_module(mid)
        if not isinstance(config.grad_clip, (int, float, type(None))):
            raise ValueError(f"grad_clip must be a number or None, got {config.grad_clip!r}")
        optims = dict(self.get_optimizers_for_module(mid))
        groups = {name: list(self.filter_param_dict_for_optimizer(self._params, opt).values())
                  for name, opt in optims.items()}
        dev = self._device
        t = batches
        n_updates = int(t["obs"].shape[0])
        dist_cls = module.get_train_action_dist_cls()
        log_alpha = self.curr_log_alpha[mid]
        target_entropy = self.target_entropy[mid]
        twin = config.twin_q
        gamma = float(config.gamma)
        sums = torch.zeros(5, device=dev)
        timestep = int(sampled_lifetime)
        pairs = module.get_target_network_pairs()
        target_updates = 0
        for i in range(n_updates):
            obs, act, nobs = t["obs"][i], t["actions"][i], t["next_obs"][i]
            rew, term = t["rewards"][i], t["terminateds"][i].float()
            alpha = torch.exp(log_alpha).detach()
            # The policy at s (reparametrised) and at s' (sampled): RLlib's draw order.
            logits = module.pi(module.pi_encoder({Columns.OBS: obs})[ENCODER_OUT])
            a_cur, logp_cur = dist_cls.from_logits(logits).rsample_and_logp()
            with torch.no_grad():
                logits_next = module.pi(module.pi_encoder({Columns.OBS: nobs})[ENCODER_OUT])
                a_next, logp_next = dist_cls.from_logits(logits_next).sample_and_logp()
                q_next = module.forward_target({Columns.OBS: nobs, Columns.ACTIONS: a_next})
                y = rew + gamma * (1.0 - term) * (q_next - alpha * logp_next)

            # Critics: each loss on its own graph, one backward for both.
            batch_sa = {Columns.OBS: obs, Columns.ACTIONS: act}
            q1 = module._qf_forward_train_helper(batch_sa, module.qf_encoder, module.qf)
            lq1 = _huber(q1, y)
            lq = lq1
            if twin:
                q2 = module._qf_forward_train_helper(batch_sa, module.qf_twin_encoder,
                                                     module.qf_twin)
                lq2 = _huber(q2, y)
                lq = lq1 + lq2
            critic_names = ["qf", "qf_twin"] if twin else ["qf"]
            for name in critic_names:
                optims[name].zero_grad(set_to_none=True)
            lq.backward()

            # Policy: through the critics as they were before this update's critic step
            # (RLlib computes every loss before applying any gradient), critics fixed.
            q_pi = module.compute_q_values({Columns.OBS: obs, Columns.ACTIONS: a_cur})
            lpi = torch.mean(alpha * logp_cur - q_pi)
            policy_params = groups["policy"]
            grads = torch.autograd.grad(lpi, policy_params)
            for p, g in zip(policy_params, grads):
                p.grad = g
            # Temperature.
            lalpha = -torch.mean(log_alpha * (logp_cur.detach() + target_entropy))
            optims["alpha"].zero_grad(set_to_none=True)
            lalpha.backward()

            for name in critic_names + ["policy", "alpha"]:
                self._clip(groups[name], config)
                optims[name].step()
            if timestep - self.last_update_ts_by_mid[mid] >= config.target_network_update_freq:
                polyak_update(pairs, float(config.tau), rounding="rllib")
                self.last_update_ts_by_mid[mid] = timestep
                target_updates += 1
            sums += torch.stack([lq1.detach(), lpi.detach(), lalpha.detach(), alpha[0] if alpha.ndim else alpha,
                                 q_pi.detach().mean()])
        means = (sums / max(n_updates, 1)).tolist()
        return {"qf_loss": means[0], "policy_loss": means[1], "alpha_loss": means[2],
                "alpha_value": means[3], "qf_mean": means[4],
                "num_target_updates": target_updates}

    def after_updates(self, module_id, sampled_lifetime: int, stats) -> None:
        """RLlib's per-update hook without its target part (done in the updates): the
        learning-rate schedules and metrics, once per call (every update of a call has the
        same env-step count, so the schedules give each the same learning rate)."""
        TorchLearner.after_gradient_based_update(
            self, timesteps={NUM_ENV_STEPS_SAMPLED_LIFETIME: sampled_lifetime})
        if stats["num_target_updates"]:
            self.metrics.log_value((module_id, NUM_TARGET_UPDATES), stats["num_target_updates"],
                                   reduce="lifetime_sum")
            self.metrics.log_value((module_id, LAST_TARGET_UPDATE_TS), sampled_lifetime,
                                   reduce="max")
        self.metrics.reduce()  # keep what the metrics hold bounded
