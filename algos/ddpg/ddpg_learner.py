"""DDPG losses and updates (paper Algorithm 2, lines 16-20) as an RLlib TorchLearner,
with TD3's three changes (Fujimoto et al. 2018) as switches.

Per update, on a batch of K transitions (s, a, r, s', terminated):

    a'     = mu'(s')  [+ clip(N(0, target_policy_noise), +-target_noise_clip), clipped to +-1]
    y      = r + gamma (1 - terminated) Q'(s', a')             (no gradient; truncation is
             [twin_q: min(Q1'(s', a'), Q2'(s', a'))]           not termination)
    L_Q    = 1/K sum (y - Q(s, a))^2   [twin_q: + the same for Q2]   critic step
    every policy_delay-th update (1: every update, plain DDPG):
    L_mu   = -1/K sum Q1(s, mu(s))                             actor step (actor params
                                                                only: the critic is frozen)
    theta' <- tau theta + (1 - tau) theta'                     soft targets, all nets
    [policy_average_tau > 0: theta_avg <- the same with that rate, the averaged actor]

Learning rates: actor_lr / critic_lr, or with ``lr_decay_env_steps`` falling linearly to
``lr_final_fraction`` of them over that many sampled env steps (set once per call).

The critic is stepped first and the actor's loss uses the updated critic (the order of
Algorithm 2 and of Lillicrap et al.). The actor and the critic(s) each have an Adam optimizer
(a twin-Q module's two critics share one), with its own learning rate and L2 weight decay
(MathWorks: L2 2e-4 critic, 1e-5 actor), and gradients clipped to global norm ``grad_clip``
(MathWorks' GradientThreshold 1; None turns clipping off). With all three switches on and
no weight decay or clipping this is SB3's / Fujimoto's TD3 update.

``update_from_arrays`` (what the DDPG Algorithm calls; algos.flat_replay_learner's, which
also moves the batches to torch and stops on a non-finite loss) runs many updates in one call
on numpy batches sampled from the flat replay buffer, with none of RLlib's per-update batch /
connector / metrics machinery; :meth:`DDPGTorchLearner.train_on_batches` is the update.
RLlib's generic ``Learner.update`` path is not used and not supported.
"""
from __future__ import annotations

from typing import Dict

from ray.rllib.core.learner.learner import POLICY_LOSS_KEY
from ray.rllib.core.learner.torch.torch_learner import TorchLearner
from ray.rllib.core.rl_module.apis import TargetNetworkAPI
from ray.rllib.utils.annotations import override
from ray.rllib.utils.framework import try_import_torch
from ray.rllib.utils.typing import ModuleID

from algos.flat_replay_learner import FlatReplayLearner, PolyakUpdate, fused_adam, set_decayed_lr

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


class DDPGTorchLearner(FlatReplayLearner):
    """DDPG's (and TD3's) update on the flat replay buffer's batches (algos.flat_replay_learner)."""

    ALGORITHM = "DDPG"
    NON_FINITE_FIX = "a lower actor_lr / critic_lr or grad_clip set"

    @override(TorchLearner)
    def build(self) -> None:
        super().build()
        self.module.foreach_module(
            lambda mid, mod: mod.make_target_networks()
            if isinstance(mod, TargetNetworkAPI)
            else None
        )
        #: Critic updates so far: the actor and the targets step every ``policy_delay``-th.
        self._num_critic_updates = 0
        #: TD3's target-policy noise: its own seeded stream.
        self._noise_generator = self.seeded_generator(7919)

    @override(TorchLearner)
    def configure_optimizers_for_module(self, module_id: ModuleID, config=None) -> None:
        module = self._module[module_id]
        for name, params, lr, wd in (
            (CRITIC_OPTIMIZER, module.critic_params(), config.critic_lr, config.critic_weight_decay),
            (ACTOR_OPTIMIZER, list(module.actor.parameters()), config.actor_lr, config.actor_weight_decay),
        ):
            self.register_optimizer(
                module_id=module_id,
                optimizer_name=name,
                optimizer=fused_adam(params, weight_decay=wd),
                params=params,
                lr_or_lr_schedule=lr,
            )

    # --- the update ----------------------------------------------------------------------
    def train_on_batches(self, module_id: ModuleID, batches, sampled_lifetime: int) -> Dict[str, float]:
        """Run ``U`` sequential updates (batches shaped (U, batch, ...)); the mean losses
        (the actor's over the updates that stepped it)."""
        module = self._module[module_id].unwrapped()
        config = self.config.get_config_for_module(module_id)
        critic_opt = self.get_optimizer(module_id, CRITIC_OPTIMIZER)
        actor_opt = self.get_optimizer(module_id, ACTOR_OPTIMIZER)
        dev = self._device
        t = batches
        n_updates = t["obs"].shape[0]
        critic_params = module.critic_params()
        actor_params = list(module.actor.parameters())
        clip = config.grad_clip
        gamma, tau = config.gamma, config.tau
        twin = module.twin_q
        noise_std, noise_clip = config.target_policy_noise, config.target_noise_clip
        delay = max(int(config.policy_delay), 1)
        soft_update = PolyakUpdate(module.get_target_network_pairs(), rounding="lerp")
        average_tau = float(config.policy_average_tau)
        average_update = (PolyakUpdate([(module.actor, module.average_actor)], rounding="lerp")
                          if module.average_actor is not None and average_tau > 0 else None)
        set_decayed_lr((critic_opt, config.critic_lr), (actor_opt, config.actor_lr),
                       sampled_lifetime=sampled_lifetime,
                       decay_env_steps=int(config.lr_decay_env_steps),
                       final_fraction=float(config.lr_final_fraction))
        sum_q_loss = torch.zeros((), device=dev)
        sum_q = torch.zeros((), device=dev)
        sum_mu_loss = torch.zeros((), device=dev)
        n_actor = 0
        for i in range(n_updates):
            obs, act, nobs = t["obs"][i], t["actions"][i], t["next_obs"][i]
            with torch.no_grad():
                next_act = module.target_actor(nobs)
                if noise_std > 0:
                    eps = torch.randn(next_act.shape, generator=self._noise_generator, device=dev) * noise_std
                    next_act = (next_act + eps.clamp(-noise_clip, noise_clip)).clamp(-1.0, 1.0)
                q_next = module.target_critic(nobs, next_act)
                if twin:
                    q_next = torch.minimum(q_next, module.target_critic2(nobs, next_act))
                y = td_target(t["rewards"][i], t["terminateds"][i], q_next, gamma)
            q = module.critic(obs, act)
            lq = critic_loss(q, y)
            if twin:
                lq = lq + critic_loss(module.critic2(obs, act), y)
            critic_opt.zero_grad(set_to_none=True)
            lq.backward()
            if clip:
                torch.nn.utils.clip_grad_norm_(critic_params, clip, foreach=True)
            critic_opt.step()
            sum_q_loss += lq.detach()
            sum_q += q.detach().mean()
            self._num_critic_updates += 1
            if self._num_critic_updates % delay:
                continue

            # Policy gradient through the (just updated) first critic, held fixed: only the
            # actor's parameters receive gradients.
            lmu = actor_loss(module.critic(obs, module.actor(obs)))
            grads = torch.autograd.grad(lmu, actor_params)
            for p, g in zip(actor_params, grads):
                p.grad = g
            if clip:
                torch.nn.utils.clip_grad_norm_(actor_params, clip, foreach=True)
            actor_opt.step()
            sum_mu_loss += lmu.detach()
            n_actor += 1
            soft_update(tau)  # soft targets (line 20)
            if average_update is not None:
                average_update(average_tau)  # the averaged actor (policy_average_tau)
        n = max(n_updates, 1)
        return {
            QF_LOSS_KEY: float(sum_q_loss) / n,
            POLICY_LOSS_KEY: float(sum_mu_loss) / max(n_actor, 1),
            QF_MEAN_KEY: float(sum_q) / n,
            "num_actor_updates": n_actor,
        }
