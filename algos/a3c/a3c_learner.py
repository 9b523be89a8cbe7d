"""A3C's loss: n-step advantage actor-critic (Mnih et al. 2016, Algorithm S3).

Only losses live here; networks are in ``a3c_rl_module.py``, targets in
``n_step_returns.py``, the asynchronous sampling loop in ``a3c.py``.

Per batch (one or more rollout fragments, as delivered by one env runner)::

    L = - mean_t[ log pi(a_t | s_t) * A_t ]                      policy gradient
        + vf_loss_coeff * mean_t[ 0.5 * (V(s_t) - R_t)^2 ]       value regression
        - entropy_coeff * mean_t[ H(pi(. | s_t)) ]               entropy bonus

with R_t the n-step returns bootstrapped from V(s_T) and A_t = R_t - V(s_t) (no gradient
through A_t). Means run over real steps only (LOSS_MASK drops the bootstrap rows).

Where the gradient is computed: here, in the Learner, on the current parameters, once per
arriving batch (see ``a3c.py`` for how stale that batch's behaviour policy may be).
"""
from __future__ import annotations

from typing import Any, Dict

import torch

from ray.rllib.connectors.learner import AddOneTsToEpisodesAndTruncate
from ray.rllib.core.columns import Columns
from ray.rllib.core.learner.learner import ENTROPY_KEY, POLICY_LOSS_KEY, VF_LOSS_KEY
from ray.rllib.core.learner.torch.torch_learner import TorchLearner
from ray.rllib.evaluation.postprocessing import Postprocessing
from ray.rllib.utils.torch_utils import explained_variance

from algos.a3c.n_step_returns import NStepAdvantages
from algos.subnormals import flush_subnormals

#: Learner metric: mean advantage of the batch (before any standardisation: the raw A_t).
ADVANTAGE_MEAN_KEY = "advantage_mean"
#: Learner metric: fraction of the value-target variance the value net explains.
VF_EXPLAINED_VAR_KEY = "vf_explained_var"
#: Learner metric: mean policy standard deviation (continuous actions only).
ACTION_STD_MEAN_KEY = "action_std_mean"

POLICY_OPTIMIZER = "policy"
VALUE_OPTIMIZER = "value"


class A3CTorchLearner(TorchLearner):
    """Applies the A3C loss to each batch it is handed."""

    def build(self) -> None:
        flush_subnormals()
        super().build()
        if (
            self._learner_connector is not None
            and self.config.add_default_connectors_to_learner_pipeline
        ):
            # One artificial row per episode chunk holding s_T (for the bootstrap V(s_T)).
            self._learner_connector.prepend(AddOneTsToEpisodesAndTruncate())
            self._learner_connector.append(
                NStepAdvantages(
                    gamma=self.config.gamma,
                    standardize_advantages=self.config.standardize_advantages,
                )
            )

    def configure_optimizers_for_module(self, module_id, config=None) -> None:
        # Policy and value net share no parameters, so each gets its own Adam and its
        # own learning rate (actor_lr, critic_lr, the common DDPG setting names).
        module = self._module[module_id].unwrapped()
        for name, params, lr in ((POLICY_OPTIMIZER, module.policy_parameters(), config.actor_lr),
                                 (VALUE_OPTIMIZER, module.value_parameters(), config.critic_lr)):
            self.register_optimizer(module_id=module_id, optimizer_name=name,
                                    optimizer=torch.optim.Adam(params), params=params,
                                    lr_or_lr_schedule=lr)

    def compute_loss_for_module(
        self,
        *,
        module_id,
        config,
        batch: Dict[str, Any],
        fwd_out: Dict[str, Any],
    ):
        module = self.module[module_id].unwrapped()
        mask = batch[Columns.LOSS_MASK].bool()
        num_valid = mask.sum().clamp(min=1)

        def masked_mean(x):
            return torch.sum(x[mask]) / num_valid

        dist = module.get_train_action_dist_cls().from_logits(
            fwd_out[Columns.ACTION_DIST_INPUTS]
        )
        logp = dist.logp(batch[Columns.ACTIONS])
        entropy = dist.entropy()
        advantages = batch[Postprocessing.ADVANTAGES].detach()
        values = module.compute_values(batch)
        targets = batch[Postprocessing.VALUE_TARGETS]

        policy_loss = -masked_mean(logp * advantages)
        vf_loss = masked_mean(0.5 * torch.pow(values - targets, 2.0))
        mean_entropy = masked_mean(entropy)
        total_loss = (
            policy_loss
            + config.vf_loss_coeff * vf_loss
            - config.entropy_coeff * mean_entropy
        )

        logged = {
            POLICY_LOSS_KEY: policy_loss,
            VF_LOSS_KEY: vf_loss,
            ENTROPY_KEY: mean_entropy,
            ADVANTAGE_MEAN_KEY: masked_mean(advantages),
            VF_EXPLAINED_VAR_KEY: explained_variance(targets[mask], values[mask]),
        }
        if getattr(module, "_continuous", False):
            logged[ACTION_STD_MEAN_KEY] = torch.exp(module._log_std).mean()
        self.metrics.log_dict(logged, key=module_id, window=1)
        return total_loss
