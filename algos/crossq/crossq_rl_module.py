"""CrossQ's and DroQ's networks: a squashed-Gaussian policy (SAC's) and twin Q nets.

Policy (``pi``; [BRN] with actor_batch_renorm, CrossQ's code)::

    obs --[BRN]--FC h1--ReLU--[BRN]--FC h2--ReLU--[BRN]--FC 2 x act_dim--> (mean, log std)
        --> tanh-squashed Gaussian in [-1, 1]   (RLlib's TorchSquashedGaussian; its
            deterministic action, for tests and evaluation, is tanh(mean))

Each Q net (``critic.q1``, ``critic.q2``), CrossQ (batch_renorm)::

    [obs, action] --BRN--FC w1--ReLU--BRN--FC w2--ReLU--BRN--FC 1--> Q(s, a)

and DroQ (critic_dropout, critic_layer_norm; no BRN)::

    [obs, action] --FC w1--Dropout--LayerNorm--ReLU--FC w2--Dropout--LayerNorm--ReLU--FC 1--> Q

BRN is batch renormalisation (algos.crossq.batch_renorm). CrossQ's critic update runs the
current and the next (s, a) through each Q net as one batch of 2B rows::

    [[s, a], [s', a'~ pi(s')]] --Q--> [Q(s, a); Q(s', a')]   (one BRN call per layer on 2B rows)

so the running statistics, and the normalisation the bootstrap target gets, are those of
both distributions at once (Bhatt et al. 2024, section 4); there are no target networks.
With ``target_networks`` (DroQ) a frozen copy ``target_critic`` exists on the learner and
gives Q(s', a').

Modes: the env runners' forward passes (``forward_inference`` / ``forward_exploration``) run
in eval mode, so BRN normalises with its running statistics and dropout is off. In the
learner the module stays in training mode (dropout on, in the target copy too, as DroQ) and
the learner switches only the BRN layers (:func:`set_batch_renorm_training`) where CrossQ
asks for running statistics: the next action's policy pass and the actor loss's Q pass.

Actions live in the normalised space [-1, 1]; RLlib's ``NormalizeAndClipActions`` connector
maps them to the env's bounds. Only the policy goes to the env runners (inference-only).
"""
from __future__ import annotations

import copy
import math
from typing import Any, Dict, List

from ray.rllib.core.columns import Columns
from ray.rllib.core.distribution.torch.torch_distribution import (TorchDeterministic,
                                                                  TorchSquashedGaussian)
from ray.rllib.core.rl_module.apis import InferenceOnlyAPI, TargetNetworkAPI
from ray.rllib.core.rl_module.torch.torch_rl_module import TorchRLModule
from ray.rllib.utils.annotations import override
from ray.rllib.utils.framework import try_import_torch

from algos.crossq.batch_renorm import BatchRenorm1d
from algos.crossq.settings import MODULE_SETTINGS, CrossQSettings

torch, nn = try_import_torch()

#: Column of the learner's forward pass: each Q net's Q(s, a), shape (B, number of Q nets).
QF_PREDS = "qf_preds"


class SquashedGaussian(TorchSquashedGaussian):
    """RLlib's tanh-squashed Gaussian on [-1, 1] whose deterministic action is tanh(mean), the
    mode the policy was trained for (RLlib's own gives the unsquashed mean)."""

    def to_deterministic(self) -> TorchDeterministic:
        return TorchDeterministic(loc=self._squash(self.loc))


def build_mlp(in_dim: int, hiddens: List[int], out_dim: int, *, batch_renorm=None,
              dropout: float = 0.0, layer_norm: bool = False) -> nn.Sequential:
    """in -> [BRN] -> (FC -> [Dropout] -> [LayerNorm] -> ReLU -> [BRN]) per hidden -> FC out.

    ``batch_renorm``: None, or the BatchRenorm1d keywords (momentum, eps, warmup_steps)."""
    layers: list = []
    if batch_renorm is not None:
        layers.append(BatchRenorm1d(in_dim, **batch_renorm))
    last = in_dim
    for width in hiddens:
        layers.append(nn.Linear(last, width))
        if dropout > 0:
            layers.append(nn.Dropout(dropout))
        if layer_norm:
            layers.append(nn.LayerNorm(width))
        layers.append(nn.ReLU())
        if batch_renorm is not None:
            layers.append(BatchRenorm1d(width, **batch_renorm))
        last = width
    layers.append(nn.Linear(last, out_dim))
    return nn.Sequential(*layers)


class TwinQ(nn.Module):
    """One or two Q nets over [obs, action]; forward gives (B, number of nets)."""

    def __init__(self, obs_dim: int, act_dim: int, hiddens: List[int], *, twin: bool,
                 **mlp_options):
        super().__init__()
        self.q1 = build_mlp(obs_dim + act_dim, hiddens, 1, **mlp_options)
        self.q2 = build_mlp(obs_dim + act_dim, hiddens, 1, **mlp_options) if twin else None

    def forward(self, obs, actions):
        x = torch.cat([obs, actions], dim=-1)
        if self.q2 is None:
            return self.q1(x)
        return torch.cat([self.q1(x), self.q2(x)], dim=-1)


def set_batch_renorm_training(net: nn.Module, mode: bool) -> None:
    """Switch only the batch-renorm layers of ``net`` between batch statistics (and their
    update) and the running statistics; dropout keeps the module's own mode."""
    for layer in net.modules():
        if isinstance(layer, BatchRenorm1d):
            layer.train(mode)


class CrossQTorchRLModule(TorchRLModule, InferenceOnlyAPI, TargetNetworkAPI):
    """model_config keys: algos.crossq.settings.MODULE_SETTINGS (defaults: CrossQSettings)."""

    @override(TorchRLModule)
    def setup(self):
        defaults = CrossQSettings()
        cfg = {name: (self.model_config or {}).get(name, getattr(defaults, name))
               for name in MODULE_SETTINGS}
        obs_dim = int(self.observation_space.shape[0])
        act_dim = int(self.action_space.shape[0])
        brn = {"momentum": float(cfg["batch_renorm_momentum"]),
               "eps": float(cfg["batch_renorm_eps"]),
               "warmup_steps": int(cfg["batch_renorm_warmup_steps"])}
        self.pi = build_mlp(obs_dim, list(cfg["actor_hiddens"]), 2 * act_dim,
                            batch_renorm=brn if cfg["actor_batch_renorm"] else None)
        self.action_dist_cls = SquashedGaussian
        # The averaged policy (policy_average_tau > 0): the deterministic policy of
        # forward_inference, moved toward pi by the learner; exploration samples from pi.
        self.average_pi = None
        self.infer_online = False  # True: forward_inference uses pi (gustrun.evaluate.online_policy)
        if float(cfg["policy_average_tau"]) > 0.0:
            self.average_pi = copy.deepcopy(self.pi)
            for p in self.average_pi.parameters():
                p.requires_grad_(False)
        self.twin_q = bool(cfg["twin_q"])
        self.uses_target_networks = bool(cfg["target_networks"])
        if not self.inference_only:
            self.critic = TwinQ(obs_dim, act_dim, list(cfg["critic_hiddens"]), twin=self.twin_q,
                                batch_renorm=brn if cfg["batch_renorm"] else None,
                                dropout=float(cfg["critic_dropout"]),
                                layer_norm=bool(cfg["critic_layer_norm"]))
            # The entropy temperature's log, learner-side (in the module, so checkpoints
            # and restores carry it).
            self.log_alpha = nn.Parameter(torch.tensor(math.log(float(cfg["initial_alpha"]))))

    # The env runners: the distribution's inputs; RLlib's connectors sample (or, for
    # evaluation, take the mode) and DDPG's noise connector may add noise after that.
    @override(TorchRLModule)
    def _forward(self, batch: Dict[str, Any], **kwargs) -> Dict[str, Any]:
        return {Columns.ACTION_DIST_INPUTS: self.pi(batch[Columns.OBS])}

    @override(TorchRLModule)
    def _forward_inference(self, batch: Dict[str, Any], **kwargs) -> Dict[str, Any]:
        net = self.pi if self.average_pi is None or self.infer_online else self.average_pi
        with torch.no_grad():
            return {Columns.ACTION_DIST_INPUTS: net(batch[Columns.OBS])}

    @override(TorchRLModule)
    def _forward_train(self, batch: Dict[str, Any], **kwargs) -> Dict[str, Any]:
        return {Columns.ACTION_DIST_INPUTS: self.pi(batch[Columns.OBS]),
                QF_PREDS: self.critic(batch[Columns.OBS], batch[Columns.ACTIONS])}

    # --- TargetNetworkAPI (DroQ's target critics; CrossQ has none) ----------------------
    @override(TargetNetworkAPI)
    def make_target_networks(self) -> None:
        if not self.uses_target_networks:
            return
        self.target_critic = copy.deepcopy(self.critic)
        for p in self.target_critic.parameters():
            p.requires_grad_(False)

    @override(TargetNetworkAPI)
    def get_target_network_pairs(self):
        if not self.uses_target_networks:
            return []
        return [(self.critic, self.target_critic)]

    @override(TargetNetworkAPI)
    def forward_target(self, batch: Dict[str, Any], **kwargs) -> Dict[str, Any]:
        return {QF_PREDS: self.target_critic(batch[Columns.OBS], batch[Columns.ACTIONS])}

    # --- InferenceOnlyAPI ---------------------------------------------------------------
    @override(InferenceOnlyAPI)
    def get_non_inference_attributes(self) -> List[str]:
        names = ["critic", "log_alpha"]
        return names + ["target_critic"] if self.uses_target_networks else names

    def get_initial_state(self):
        return {}
