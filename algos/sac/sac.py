"""The SAC baseline (paper section 3.4, Figure 10, Table 3): RLlib's own SAC, new API stack.

The comparison with DDPG is only fair when both get the same experiment settings, so
``SACSettings`` is ``algos.off_policy.OffPolicySettings`` (DDPG's names, defaults and bounds:
network sizes, learning rates, gamma, tau, batch, buffer, warm-up, gradient clip, HER) plus
SAC's own, and ``SACSettings.apply`` maps them onto RLlib's ``SACConfig``. Environment, env runners, seeds and callbacks (the
episode metrics) are added by the experiment runner, as for DDPG, so SAC logs the same
metric names.

What is RLlib's and what is ours:

- ``GustSACConfig`` / ``GustSAC`` are RLlib's ``SACConfig`` / ``SAC`` with one change:
  ``validate()`` also accepts a replay buffer given as a dotted-path string (the modified
  HER buffer, ``algos.replay.her_episode_buffer``). RLlib's ``SACConfig.validate`` only accepts its own
  buffer names, and a class object as ``type`` crashes (reference facts, "Ray 2.60").
  ``GustSAC.get_default_config`` returns ``GustSACConfig`` so that a config that went
  through ``to_dict()`` (``tune.Tuner(config.algo_class, param_space=config)``) comes back
  as the same class and keeps that relaxed check.
- Networks, losses, target updates, the entropy temperature: RLlib's. On the flat-replay
  path the update runs in ``algos.sac.fast_learner`` (the same losses and optimizers, many
  updates per call, one backward per loss, fused Adam): one update equals RLlib's
  ``Learner.update`` from the same state and seed (tests/baselines/test_sac_fast_learner.py),
  in less time (figures: docs/algorithms.md, benchmarks/peer_throughput.py).
- Replay (``flat_replay``, default on): the same flat numpy buffer as DDPG
  (``algos.replay.HERTransitionReplayBuffer``, uniform, with the same HER rule), whose
  ready batches go straight to the learner (``algos.off_policy``, the loop DDPG uses;
  DQN's loop otherwise). Same buffer as DDPG = fairer comparison, and faster than RLlib's
  episode-buffer path (``benchmarks/algo_throughput.py`` measures both). ``flat_replay:
  false`` runs RLlib's own buffers (with ``her``: algos.replay.her_episode_buffer, by
  dotted path; with ``prioritized_replay``: RLlib's prioritized one).

Choices where the paper is silent (it gives no SAC hyper-parameters):

- Uniform replay, as DDPG uses, not RLlib's default prioritized buffer.
- ``updates_per_step`` (1.0) and ``rollout_fragment_length`` (64): DDPG's names and
  defaults, so both make the same number of updates per env step.
- RLlib's SAC builds the actor and the critic from one ``model_config``
  (``fcnet_hiddens``), so ``actor_hiddens`` and ``critic_hiddens`` must be equal. With
  ``[400, 300]`` the actor is obs -> 400 -> 300 -> (mean, log std); each of the twin
  critics encodes obs -> 400 -> 300 and action -> 400 -> 300, concatenates them,
  -> 300 -> Q (RLlib's two extra 256-wide fusion layers are switched off to stay close
  to DDPG's two-stream critic).
"""
from __future__ import annotations

import importlib
from dataclasses import dataclass
from typing import Union

import numpy as np

from ray.rllib.algorithms.sac import SAC, SACConfig

from algos.metrics import HER_RELABELED_TRANSITIONS
from algos.off_policy import (FlatReplayCheckpoints, OffPolicySettings, check_async_sampling,
                              flat_replay_training_step)
from algos.replay.her import HERSettings
from algos.sac.catalog import CRITIC_LAYOUTS, MODEL_CRITIC_LAYOUT
from algos.settings import (SettingChecker, SettingsError, check_info_keys, set_attributes,
                            setting)

#: The modified HER buffers for SAC: RLlib's episode buffers plus the shared HER rule
#: (written with DDPG's, algos/replay/her_episode_buffer.py), selected by dotted path.
HER_BUFFER_TYPE = "algos.replay.her_episode_buffer.HEREpisodeReplayBuffer"
HER_PRIORITIZED_BUFFER_TYPE = "algos.replay.her_episode_buffer.HERPrioritizedEpisodeReplayBuffer"

_RLLIB_EPISODE_BUFFERS = (
    "EpisodeReplayBuffer",
    "PrioritizedEpisodeReplayBuffer",
    "MultiAgentEpisodeReplayBuffer",
    "MultiAgentPrioritizedEpisodeReplayBuffer",
)


@dataclass(frozen=True)
class SACSettings(OffPolicySettings):
    """Every SAC setting an experiment YAML may give (``algorithm.settings``): the shared
    off-policy ones (algos.off_policy.OffPolicySettings; same names, defaults and meaning as
    DDPG's) and SAC's own below."""

    ALGORITHM = "SAC"

    alpha_lr: float = setting(3e-4, "positive")
    """Adam learning rate of the entropy temperature alpha (RLlib default)."""
    initial_alpha: float = setting(1.0, "positive")
    """Starting entropy temperature (RLlib default)."""
    target_entropy: Union[str, float] = setting("auto")
    """Entropy target; "auto" = -(action dimensions), e.g. -10 for the biped."""
    twin_q: bool = setting(True, "boolean")
    """Two Q nets, the minimum used in targets (clipped double-Q)."""
    critic_layout: str = setting("concat", "one_of", CRITIC_LAYOUTS)
    """Each critic's encoder: "concat" ([obs, action] through the hidden sizes: SB3's SAC
    critic and DDPG's concat one, 142k parameters for 400-300) or "multi_stream" (RLlib's:
    an action MLP as wide as the obs one plus a fusion layer, 443k); algos/sac/catalog.py."""
    prioritized_replay: bool = setting(False, "boolean")
    """RLlib's prioritized episode buffer instead of uniform replay (with her: its HER twin);
    needs flat_replay: false."""
    flat_replay: bool = setting(True, "boolean")
    """Replay from DDPG's flat numpy buffer (algos.replay.HERTransitionReplayBuffer, with the
    same HER rule) and hand the learner ready batches; false = RLlib's episode buffers (which
    store_buffer_in_checkpoints never saves)."""

    def check(self, check: SettingChecker) -> None:
        super().check(check)
        if list(self.actor_hiddens) != list(self.critic_hiddens):
            check.fail("critic_hiddens", self.critic_hiddens,
                       f"actor_hiddens' {list(self.actor_hiddens)}: RLlib's SAC builds actor "
                       "and critics from one model_config")
        if self.prioritized_replay is True and self.flat_replay is True:
            check.fail("flat_replay", self.flat_replay,
                       "false with prioritized_replay: true (the flat buffer is uniform)")
        if isinstance(self.lr_decay_env_steps, int) and self.lr_decay_env_steps > 0:
            check.fail("lr_decay_env_steps", self.lr_decay_env_steps,
                       "0: SAC's learning rates are RLlib's schedules (DDPG and CrossQ decay theirs)")
        if self.mirror_augmentation is True and self.flat_replay is False:
            check.fail("mirror_augmentation", self.mirror_augmentation,
                       "false with flat_replay: false (the mirror is the flat learner's)")
        if self.async_sampling is True and self.flat_replay is False:
            check.fail("async_sampling", self.async_sampling,
                       "false with flat_replay: false (the async loop is the flat buffer's)")

    def apply(self, config: "GustSACConfig") -> "GustSACConfig":
        """The one path onto RLlib's SAC config: the nets into its model_config, the buffer
        into its replay_buffer_config, every other setting an attribute."""
        attrs = self.rllib_attributes()
        hiddens = [int(w) for w in attrs.pop("actor_hiddens")]
        del attrs["critic_hiddens"]  # equal to actor_hiddens (checked)
        capacity = attrs.pop("replay_buffer_capacity")
        layout = attrs.pop("critic_layout")
        prioritized = attrs.pop("prioritized_replay")
        if prioritized:
            # RLlib's SAC defaults for prioritised replay.
            buffer = {"type": "PrioritizedEpisodeReplayBuffer", "capacity": capacity,
                      "alpha": 0.6, "beta": 0.4}
        else:
            buffer = {"type": "EpisodeReplayBuffer", "capacity": capacity}
        if self.her_settings.her and not self.flat_replay:
            buffer.update(type=her_buffer_type(prioritized=prioritized),
                          her_window=self.her_settings.her_window,
                          her_bonus=self.her_settings.her_bonus,
                          fall_info_key=self.her_settings.fall_info_key)
        # A whole dict, not SACConfig.training's merge: a uniform buffer gets no alpha/beta.
        config.replay_buffer_config = buffer
        set_attributes(config, attrs)
        # The encoder is obs -> hiddens[:-1] -> hiddens[-1]; no extra head layers, so the
        # actor is exactly obs -> 400 -> 300 -> outputs like DDPG's.
        config.rl_module(model_config={
            "fcnet_hiddens": hiddens,
            "fcnet_activation": "relu",
            "head_fcnet_hiddens": [],
            # RLlib's default fuses the critic's obs and action streams through two extra
            # 256-wide dense layers; DDPG's critic has none, so neither has SAC's.
            "fusionnet_hiddens": [],
            MODEL_CRITIC_LAYOUT: layout,
        })
        return config


class GustSACConfig(SACConfig):
    """RLlib's SACConfig whose ``validate()`` also accepts a dotted-path buffer type.

    It also knows ``updates_per_step`` (gradient updates per sampled env step, DDPG's
    setting). RLlib's ``training_intensity`` is a replayed/sampled ratio against a
    "native" ratio that counts num_env_runners + 1 samplers while only the remote ones
    sample; validate() sets training_intensity so that the updates per sampled step come
    out as asked for the config's env-runner layout.
    """

    def __init__(self, algo_class=None):
        super().__init__(algo_class=algo_class or GustSAC)
        #: Gradient updates per sampled env step; None leaves training_intensity alone.
        self.updates_per_step = None
        #: Replay from the flat numpy buffer (GustSAC.training_step's own loop).
        self.flat_replay = False
        #: With flat_replay: sample on the remote runners while the learner updates.
        self.async_sampling = False
        #: With flat_replay: save the flat buffer with checkpoints (GustSAC.get_state).
        self.store_buffer_in_checkpoints = True
        #: The modified HER of the flat buffer (SACSettings.her_settings, flat).
        set_attributes(self, HERSettings().flat())

    def get_default_learner_class(self):
        from algos.sac.fast_learner import GustSACTorchLearner

        return GustSACTorchLearner

    def get_default_rl_module_spec(self):
        """RLlib's SAC module with GustSACCatalog (the critic layout, algos/sac/catalog.py)."""
        from ray.rllib.algorithms.sac.torch.default_sac_torch_rl_module import (
            DefaultSACTorchRLModule,
        )
        from ray.rllib.core.rl_module.rl_module import RLModuleSpec

        from algos.sac.catalog import GustSACCatalog

        return RLModuleSpec(module_class=DefaultSACTorchRLModule, catalog_class=GustSACCatalog)

    def validate(self) -> None:
        if self.async_sampling and not self.in_evaluation:
            check = SettingChecker("SAC")
            check_async_sampling(check, self.num_env_runners)
            check.done()
        if self.updates_per_step is not None and not self.in_evaluation:
            samplers = max(self.num_env_runners, 1)
            self.training_intensity = (
                float(self.updates_per_step)
                * self.total_train_batch_size
                * samplers
                / max(self.num_env_runners + 1, 1)
            )
        buffer_type = self.replay_buffer_config.get("type")
        if isinstance(buffer_type, type) and buffer_type.__name__ not in _RLLIB_EPISODE_BUFFERS:
            # update_from_dict (the to_dict() round trip Tune makes) turns the dotted path
            # into the class, which SACConfig.validate rejects and RLlib's buffer factory
            # mishandles: store the dotted path again.
            buffer_type = f"{buffer_type.__module__}.{buffer_type.__qualname__}"
            self.replay_buffer_config["type"] = buffer_type
        if (
            isinstance(buffer_type, str)
            and "." in buffer_type
            and buffer_type not in _RLLIB_EPISODE_BUFFERS
        ):
            # SACConfig.validate only knows RLlib's episode buffer names; validate the
            # rest of the config as if uniform replay were chosen, then put the dotted
            # path back (RLlib's buffer factory imports it by that path).
            self.replay_buffer_config["type"] = "EpisodeReplayBuffer"
            try:
                super().validate()
            finally:
                self.replay_buffer_config["type"] = buffer_type
        else:
            super().validate()


class GustSAC(FlatReplayCheckpoints, SAC):
    """RLlib's SAC, with ``GustSACConfig`` as its default config class.

    With the HER buffer it also reports HER_RELABELED_TRANSITIONS (lifetime) at the top
    level of the result, as DDPG does (algos/metrics.py).
    """

    BUFFER_STATE_KEY = "sac_replay_buffer"
    CREDIT_STATE_KEY = "sac_update_credit"

    @classmethod
    def get_default_config(cls) -> GustSACConfig:
        return GustSACConfig()

    def setup(self, config) -> None:
        super().setup(config)
        her = HERSettings.of(self.config)
        if her.her:
            check_info_keys(self, {"fall_info_key": her.fall_info_key}, "SAC")
        self._flat_buffer = None
        if self.config.flat_replay:
            from algos.replay import HERTransitionReplayBuffer

            seed = self.config.seed
            self._flat_buffer = HERTransitionReplayBuffer(
                int(self.config.replay_buffer_config["capacity"]),
                # Its own stream, derived from the run's seed (None: fresh entropy).
                rng=np.random.default_rng(None if seed is None else [int(seed), 0x5AC]),
                her=her,
            )
        # Fractional updates owed (algos.off_policy).
        self._update_credit = 0.0

    def training_step(self) -> None:
        if self._flat_buffer is not None:
            self._flat_replay_training_step()
            buffer = self._flat_buffer
        else:
            super().training_step()
            buffer = self.local_replay_buffer
        num_relabeled = getattr(buffer, "num_relabeled", None)
        if num_relabeled is not None:
            self.metrics.log_value(
                HER_RELABELED_TRANSITIONS, int(num_relabeled), reduce="max"
            )


    def _flat_replay_training_step(self) -> None:
        """The shared off-policy step (algos.off_policy) on the flat buffer; the learner
        (algos.sac.fast_learner) runs RLlib's SAC update on the ready numpy batches.
        Exactly ``updates_per_step`` updates per sampled env step on average."""
        cfg = self.config
        flat_replay_training_step(self, self._flat_buffer,
                                  updates_per_step=float(cfg.updates_per_step or 1.0),
                                  batch_size=int(cfg.total_train_batch_size),
                                  async_sampling=bool(cfg.async_sampling))

    # --- checkpoints: the flat buffer too (algos.off_policy.FlatReplayCheckpoints) -------
    def flat_replay_buffer(self):
        return self._flat_buffer


def her_buffer_type(prioritized: bool = False) -> str:
    """Dotted path of the modified HER buffer; a SettingsError if it is not importable."""
    dotted = HER_PRIORITIZED_BUFFER_TYPE if prioritized else HER_BUFFER_TYPE
    module_name, class_name = dotted.rsplit(".", 1)
    try:
        module = importlib.import_module(module_name)
    except ImportError as err:
        raise SettingsError("SAC", [("her", f"the modified HER buffer ({dotted}) cannot be "
                                            f"imported ({err}); set her: false")]) from None
    if not hasattr(module, class_name):
        raise SettingsError("SAC", [("her", f"{module_name} has no {class_name}; set her: false")])
    return dotted


def make_config(**settings) -> GustSACConfig:
    """RLlib's SAC configured from the experiment's ``algorithm.settings``; bad or unknown
    ones raise one SettingsError (a ValueError) listing them all. The runner adds env, env
    runners, seeds and callbacks."""
    return SACSettings.from_settings(settings).apply(GustSACConfig())
