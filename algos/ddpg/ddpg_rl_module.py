"""DDPG networks (paper section 2.4, Figures 4 and 5): deterministic actor, two-stream critic.

Actor (Figure 4)::

    obs --FC 400--ReLU--FC 300--ReLU--FC act_dim--tanh--> action in [-1, 1]

Critic (Figure 5, MathWorks' layout: the two streams are added, then ReLU)::

    obs ----FC 400--ReLU--FC 300--+
                                  +--(add)--ReLU--FC 1--> Q(s, a)
    action --------------FC 300---+

The last hidden size of the state stream is also the action stream's width; "merged
300 -> Q" is the addition followed by the output layer. Target copies of both
(``target_actor``, ``target_critic``) exist only on the learner side; env runners build
the inference-only module (actor alone).

Actions live in the normalised space [-1, 1]; RLlib's ``NormalizeAndClipActions`` connector
(``normalize_actions=True``, the default) maps them to the env's bounds.
"""
from __future__ import annotations

import copy
from typing import Any, Dict, List

from ray.rllib.core.columns import Columns
from ray.rllib.core.rl_module.apis import InferenceOnlyAPI, TargetNetworkAPI
from ray.rllib.core.rl_module.torch.torch_rl_module import TorchRLModule
from ray.rllib.utils.annotations import override
from ray.rllib.utils.framework import try_import_torch

torch, nn = try_import_torch()

#: Column of the learner's forward pass: Q(s, a) for the batch's actions.
QF_PREDS = "qf_preds"


class DDPGActor(nn.Module):
    def __init__(self, obs_dim: int, act_dim: int, hiddens: List[int]):
        super().__init__()
        layers, last = [], obs_dim
        for h in hiddens:
            layers += [nn.Linear(last, h), nn.ReLU()]
            last = h
        layers += [nn.Linear(last, act_dim), nn.Tanh()]
        self.net = nn.Sequential(*layers)

    def forward(self, obs):
        return self.net(obs)


class DDPGCritic(nn.Module):
    """Two streams: state through ``hiddens``, action through one layer of hiddens[-1].
    ``layer_norm``: LayerNorm before every ReLU (on the merged sum for the last)."""

    def __init__(self, obs_dim: int, act_dim: int, hiddens: List[int], layer_norm: bool = False):
        super().__init__()
        if not hiddens:
            raise ValueError("critic_hiddens: need at least one layer, e.g. [400, 300]")
        layers, last = [], obs_dim
        for i, h in enumerate(hiddens):
            layers.append(nn.Linear(last, h))
            if i < len(hiddens) - 1:
                layers += [nn.LayerNorm(h), nn.ReLU()] if layer_norm else [nn.ReLU()]
            last = h
        self.state_stream = nn.Sequential(*layers)
        self.action_stream = nn.Linear(act_dim, hiddens[-1])
        self.merged_norm = nn.LayerNorm(hiddens[-1]) if layer_norm else nn.Identity()
        self.out = nn.Linear(hiddens[-1], 1)

    def forward(self, obs, action):
        merged = torch.relu(self.merged_norm(self.state_stream(obs) + self.action_stream(action)))
        return self.out(merged).squeeze(-1)


class ConcatCritic(nn.Module):
    """Fujimoto et al.'s (and SB3's) critic: [obs, action] --FC--ReLU-- ... --FC 1--> Q(s, a).

    Unlike the two-stream critic, the action passes through every hidden layer.
    ``layer_norm``: LayerNorm between every hidden FC and its ReLU."""

    def __init__(self, obs_dim: int, act_dim: int, hiddens: List[int], layer_norm: bool = False):
        super().__init__()
        if not hiddens:
            raise ValueError("critic_hiddens: need at least one layer, e.g. [400, 300]")
        layers, last = [], obs_dim + act_dim
        for h in hiddens:
            layers += [nn.Linear(last, h)] + ([nn.LayerNorm(h)] if layer_norm else []) + [nn.ReLU()]
            last = h
        layers.append(nn.Linear(last, 1))
        self.net = nn.Sequential(*layers)

    def forward(self, obs, action):
        return self.net(torch.cat([obs, action], dim=-1)).squeeze(-1)


#: critic_layout -> critic class.
CRITIC_LAYOUTS = {"two_stream": DDPGCritic, "concat": ConcatCritic}


class DDPGTorchRLModule(TorchRLModule, InferenceOnlyAPI, TargetNetworkAPI):
    """model_config keys: ``actor_hiddens`` (default [400, 300]), ``critic_hiddens``,
    ``twin_q`` (default False: a second critic ``critic2`` of the same layout, TD3's clipped
    double Q; Fujimoto et al. 2018), ``critic_layout`` ("two_stream", the paper's Figure 5,
    default; or "concat", Fujimoto's and SB3's), ``critic_layer_norm`` (default False),
    ``policy_average`` (default False: an averaged copy ``average_actor`` of the actor, which
    the learner moves toward it, is the deterministic policy of :meth:`forward_inference`
    and :meth:`inference_actor`; exploration acts with ``actor``)."""

    @override(TorchRLModule)
    def setup(self):
        obs_dim = int(self.observation_space.shape[0])
        act_dim = int(self.action_space.shape[0])
        cfg = self.model_config or {}
        self.actor = DDPGActor(obs_dim, act_dim, list(cfg.get("actor_hiddens", [400, 300])))
        self.twin_q = bool(cfg.get("twin_q", False))
        self.average_actor = None
        self.infer_online = False  # True: inference_actor is actor (gustrun.evaluate.online_policy)
        if cfg.get("policy_average", False):
            self.average_actor = copy.deepcopy(self.actor)
            for p in self.average_actor.parameters():
                p.requires_grad_(False)
        if not self.inference_only:
            critic_hiddens = list(cfg.get("critic_hiddens", [400, 300]))
            critic_class = CRITIC_LAYOUTS[cfg.get("critic_layout", "two_stream")]
            norm = bool(cfg.get("critic_layer_norm", False))
            self.critic = critic_class(obs_dim, act_dim, critic_hiddens, layer_norm=norm)
            if self.twin_q:
                self.critic2 = critic_class(obs_dim, act_dim, critic_hiddens, layer_norm=norm)

    # Inference and exploration both return the deterministic action; the OU noise is
    # added by the module-to-env connector (algos.exploration), which knows each
    # sub-env's noise state and scale.
    @override(TorchRLModule)
    def _forward(self, batch: Dict[str, Any], **kwargs) -> Dict[str, Any]:
        return {Columns.ACTIONS: self.actor(batch[Columns.OBS])}

    @override(TorchRLModule)
    def _forward_exploration(self, batch: Dict[str, Any], **kwargs) -> Dict[str, Any]:
        return {Columns.ACTIONS: self.actor(batch[Columns.OBS])}

    @override(TorchRLModule)
    def _forward_inference(self, batch: Dict[str, Any], **kwargs) -> Dict[str, Any]:
        return {Columns.ACTIONS: self.inference_actor()(batch[Columns.OBS])}

    def inference_actor(self):
        """The deterministic policy's net: the averaged actor where there is one (and
        ``infer_online`` is off)."""
        if self.average_actor is None or self.infer_online:
            return self.actor
        return self.average_actor

    @override(TorchRLModule)
    def _forward_train(self, batch: Dict[str, Any], **kwargs) -> Dict[str, Any]:
        return {
            Columns.ACTIONS: self.actor(batch[Columns.OBS]),
            QF_PREDS: self.critic(batch[Columns.OBS], batch[Columns.ACTIONS]),
        }

    # --- TargetNetworkAPI ---------------------------------------------------------------
    @override(TargetNetworkAPI)
    def make_target_networks(self) -> None:
        self.target_actor = copy.deepcopy(self.actor)
        self.target_critic = copy.deepcopy(self.critic)
        targets = [self.target_actor, self.target_critic]
        if self.twin_q:
            self.target_critic2 = copy.deepcopy(self.critic2)
            targets.append(self.target_critic2)
        for net in targets:
            for p in net.parameters():
                p.requires_grad_(False)

    @override(TargetNetworkAPI)
    def get_target_network_pairs(self):
        pairs = [(self.actor, self.target_actor), (self.critic, self.target_critic)]
        if self.twin_q:
            pairs.append((self.critic2, self.target_critic2))
        return pairs

    def critic_params(self) -> list:
        """Parameters of the critic(s): one optimizer steps both critics of a twin-Q module."""
        params = list(self.critic.parameters())
        if self.twin_q:
            params += list(self.critic2.parameters())
        return params

    @override(TargetNetworkAPI)
    def forward_target(self, batch: Dict[str, Any], **kwargs) -> Dict[str, Any]:
        next_obs = batch[Columns.NEXT_OBS]
        return {"q_target_next": self.target_critic(next_obs, self.target_actor(next_obs))}

    # --- InferenceOnlyAPI ---------------------------------------------------------------
    @override(InferenceOnlyAPI)
    def get_non_inference_attributes(self) -> List[str]:
        names = ["critic", "target_actor", "target_critic"]
        if self.twin_q:
            names += ["critic2", "target_critic2"]
        return names

    def get_initial_state(self):
        return {}
