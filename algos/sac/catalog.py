"""SAC's critics as DDPG's concat critic: [obs, action] -> 400 -> 300 -> Q (issue 12 item 5).

RLlib 2.60's SAC catalog encodes a continuous action with its own MLP as wide as the
observation's (10 -> 400 -> 300), then fuses the two 300-wide outputs through one more
600 -> 300 layer: 443k parameters a critic against DDPG's two-stream critic's 141k, and most
of what a SAC update cost beside a DDPG one (docs/algorithms.md has the measured times).
``critic_layout: concat`` (SACSettings, the default)
gives each critic one MLP over the concatenated observation and action, with the actor's
hidden sizes (142k parameters: SB3's and Fujimoto's critic, DDPG's ``critic_layout:
concat``); ``multi_stream`` keeps RLlib's. Only the encoder changes: the head (300 -> 1),
the losses and the update are RLlib's.
"""
from __future__ import annotations

import gymnasium as gym

from ray.rllib.algorithms.sac.sac_catalog import SACCatalog
from ray.rllib.core.columns import Columns
from ray.rllib.core.models.configs import MLPEncoderConfig
from ray.rllib.utils.framework import try_import_torch

torch, nn = try_import_torch()

#: model_config key of the critic layout (set by algos.sac.sac.make_config).
MODEL_CRITIC_LAYOUT = "gustwind_critic_layout"
CRITIC_LAYOUTS = ("concat", "multi_stream")


class ConcatQEncoder(nn.Module):
    """The Q encoder over [obs, action]: RLlib's MLP encoder on the concatenation."""

    def __init__(self, mlp):
        super().__init__()
        self.net = mlp

    def forward(self, batch, **kwargs):
        x = torch.cat([batch[Columns.OBS], batch[Columns.ACTIONS]], dim=-1)
        return self.net({Columns.OBS: x})


class GustSACCatalog(SACCatalog):
    """SACCatalog whose continuous Q encoder follows ``model_config[MODEL_CRITIC_LAYOUT]``."""

    def _build_qf_encoder_continuous(self, framework: str):
        layout = self._model_config_dict.get(MODEL_CRITIC_LAYOUT, "multi_stream")
        if layout == "multi_stream":
            return super()._build_qf_encoder_continuous(framework)
        if layout != "concat" or framework != "torch":
            raise ValueError(f"SAC setting `critic_layout` = {layout!r} is invalid: set it to "
                             f"one of {list(CRITIC_LAYOUTS)} (torch)")
        assert isinstance(self.action_space, gym.spaces.Box)
        hiddens = list(self._model_config_dict["fcnet_hiddens"])
        config = MLPEncoderConfig(
            input_dims=(self.observation_space.shape[0] + self.action_space.shape[0],),
            hidden_layer_dims=hiddens[:-1],
            hidden_layer_activation=self._model_config_dict["fcnet_activation"],
            output_layer_dim=self.latent_dims[0],
            output_layer_activation=self._model_config_dict["fcnet_activation"],
        )
        return ConcatQEncoder(config.build(framework=framework))
