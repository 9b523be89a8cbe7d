"""A3C's networks: a Gaussian (or categorical) policy and a separate state-value net.

Only networks and forward passes live here; the loss is in ``a3c_learner.py``.

Forward passes::

    policy (all phases)                       value (learner only)

    obs ─► MLP(actor_hiddens, tanh) ─► mean   obs ─► MLP(critic_hiddens, tanh) ─► V(s)
                         log_std (free parameter, one per action dim)
    ACTION_DIST_INPUTS = concat(mean, log_std)        (Box: diagonal Gaussian)
    obs ─► MLP(actor_hiddens, tanh) ─► logits          (Discrete: categorical)

The policy and the value net share no layers, so ``actor_lr`` and ``critic_lr`` act on
disjoint parameters. Env runners build the module with ``inference_only=True`` and so
carry no value net (it is listed in ``get_non_inference_attributes``).

Choices: tanh hidden units (the 2016 A3C used them for its continuous-control nets and
they keep the Gaussian mean bounded early on); a state-independent log-std, started at
``log(initial_action_std)``, so exploration shrinks only as fast as the policy gradient
and the entropy bonus allow.
"""
from __future__ import annotations

import math
from typing import Any, Dict, Optional

import gymnasium as gym
import torch
from torch import nn

from ray.rllib.core.columns import Columns
from ray.rllib.core.distribution.torch.torch_distribution import (
    TorchCategorical,
    TorchDiagGaussian,
)
from ray.rllib.core.rl_module.apis import InferenceOnlyAPI, ValueFunctionAPI
from ray.rllib.core.rl_module.torch import TorchRLModule

#: model_config keys this module reads (set by A3CConfig from the settings).
MODEL_ACTOR_HIDDENS = "actor_hiddens"
MODEL_CRITIC_HIDDENS = "critic_hiddens"
MODEL_INITIAL_ACTION_STD = "initial_action_std"


def _mlp(in_dim: int, hiddens, out_dim: int) -> nn.Sequential:
    layers = []
    for width in hiddens:
        layers += [nn.Linear(in_dim, int(width)), nn.Tanh()]
        in_dim = int(width)
    layers.append(nn.Linear(in_dim, out_dim))
    return nn.Sequential(*layers)


class A3CTorchRLModule(TorchRLModule, ValueFunctionAPI, InferenceOnlyAPI):
    """Policy + state-value networks of A3C (separate, no shared encoder)."""

    def setup(self):
        if not isinstance(self.observation_space, gym.spaces.Box) or len(
            self.observation_space.shape
        ) != 1:
            raise ValueError(
                f"A3C: observation space {self.observation_space} is not a flat Box; "
                "flatten the observations (e.g. a FlattenObservations connector)"
            )
        obs_dim = int(self.observation_space.shape[0])
        actor_hiddens = self.model_config.get(MODEL_ACTOR_HIDDENS, [400, 300])
        critic_hiddens = self.model_config.get(MODEL_CRITIC_HIDDENS, [400, 300])

        if isinstance(self.action_space, gym.spaces.Box):
            self._continuous = True
            act_dim = int(self.action_space.shape[0])
            self._policy_net = _mlp(obs_dim, actor_hiddens, act_dim)
            initial_std = float(self.model_config.get(MODEL_INITIAL_ACTION_STD, 0.5))
            self._log_std = nn.Parameter(
                torch.full((act_dim,), math.log(initial_std), dtype=torch.float32)
            )
        elif isinstance(self.action_space, gym.spaces.Discrete):
            self._continuous = False
            self._policy_net = _mlp(obs_dim, actor_hiddens, int(self.action_space.n))
        else:
            raise ValueError(
                f"A3C: action space {self.action_space} is neither Box nor Discrete"
            )
        self._value_net = _mlp(obs_dim, critic_hiddens, 1)

    # --- forward passes -------------------------------------------------------------------
    def _action_dist_inputs(self, obs: torch.Tensor) -> torch.Tensor:
        out = self._policy_net(obs)
        if self._continuous:
            out = torch.cat([out, self._log_std.expand_as(out)], dim=-1)
        return out

    def _forward(self, batch: Dict[str, Any], **kwargs) -> Dict[str, Any]:
        return {Columns.ACTION_DIST_INPUTS: self._action_dist_inputs(batch[Columns.OBS])}

    def compute_values(
        self, batch: Dict[str, Any], embeddings: Optional[Any] = None
    ) -> torch.Tensor:
        return self._value_net(batch[Columns.OBS]).squeeze(-1)

    # --- parameter groups (one optimizer each, see the learner) ---------------------------
    def policy_parameters(self):
        params = list(self._policy_net.parameters())
        if self._continuous:
            params.append(self._log_std)
        return params

    def value_parameters(self):
        return list(self._value_net.parameters())

    # --- action distributions -------------------------------------------------------------
    def _dist_cls(self):
        return TorchDiagGaussian if self._continuous else TorchCategorical

    def get_inference_action_dist_cls(self):
        return self._dist_cls()

    def get_exploration_action_dist_cls(self):
        return self._dist_cls()

    def get_train_action_dist_cls(self):
        return self._dist_cls()

    def get_non_inference_attributes(self):
        return ["_value_net"]
