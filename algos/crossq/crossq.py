"""CrossQ (Bhatt et al., ICLR 2024) and DroQ (Hiraoka et al. 2022) on RLlib's new API stack,
on the off-policy loop and the flat replay buffer DDPG and SAC use.

One algorithm, its variants as settings (algos.crossq.settings, the one home of every
setting): CrossQ is batch renormalisation in the critics and no target networks; DroQ is
dropout and LayerNorm in the critics, target networks and a high update-to-data ratio. The
actor is SAC's squashed Gaussian with a learned entropy temperature in both.

Files, one role each (as algos/ddpg):
- ``crossq.py`` (this): ``CrossQConfig`` (settings onto RLlib, ``validate()``) and
  ``CrossQ`` (training_step).
- ``crossq_rl_module.py``: the networks.  ``crossq_learner.py``: the losses and updates.
- ``batch_renorm.py``: the batch-renormalisation layer.  ``settings.py``: the settings.

One training_step is ``algos.off_policy.flat_replay_training_step``: sample (actions drawn
from the policy, uniform during the random warm-up, plus DDPG's noise connector's added
noise where asked: the paper's wind-adaptive exploration), store in the flat buffer (the
paper's HER relabels falls), run ``updates_per_step`` x (new env steps) updates through the
learner's ``update_from_arrays``, sync the policy's weights (batch renorm's running
statistics with them) to the env runners.

Checkpoints carry the networks, optimizers, the temperature, batch renorm's statistics and
(``store_buffer_in_checkpoints``) the replay buffer, as DDPG's do.

Limits: 0 or 1 Learner (``num_learners``), single agent, continuous actions.
"""
from __future__ import annotations

from typing import Any, Dict

import numpy as np

from ray.rllib.algorithms.algorithm import Algorithm
from ray.rllib.algorithms.algorithm_config import AlgorithmConfig, NotProvided
from ray.rllib.core.rl_module.rl_module import RLModuleSpec
from ray.rllib.utils.annotations import override

from algos.crossq.settings import MODULE_SETTINGS, SETTINGS_OF, CrossQSettings
from algos.ddpg.ddpg import with_ddpg_callbacks
from algos.ddpg.exploration import OUNoiseConnector, set_uniform_actions
from algos.metrics import HER_RELABELED_TRANSITIONS
from algos.off_policy import (FlatReplayCheckpoints, check_async_sampling,
                              flat_replay_training_step, sampled_lifetime)
from algos.replay.her import HERSettings
from algos.replay.transition_buffer import HERTransitionReplayBuffer
from algos.settings import SettingChecker, check_info_keys

#: The replay buffer's random stream, apart from the run's others (SeedSequence spawn key).
_BUFFER_STREAM = 0xC2055


class CrossQConfig(AlgorithmConfig):
    """CrossQ's / DroQ's RLlib config: every CrossQSettings setting as an attribute (their
    defaults, docs and bounds are CrossQSettings'), set by :meth:`CrossQSettings.apply` and
    read back by ``validate()`` (a config that went through Tune's to_dict round trip, or
    was changed by hand, is checked as one from a file)."""

    def __init__(self, algo_class=None):
        super().__init__(algo_class=algo_class or CrossQ)
        CrossQSettings().apply(self)
        self.lr = None  # unused: actor_lr, critic_lr, alpha_lr
        self.min_sample_timesteps_per_iteration = 1000
        self.min_time_s_per_iteration = 0
        # DDPG's exploration callback: seeds each episode's noise, sets sigma from the wind.
        self.callbacks_class = with_ddpg_callbacks(None)

    def settings(self) -> CrossQSettings:
        """The settings this config holds, checked (one SettingsError lists every bad one)."""
        check = SettingChecker(CrossQSettings.ALGORITHM)
        settings = CrossQSettings.from_config(self, check)
        check.done()
        return settings

    @override(AlgorithmConfig)
    def callbacks(self, callbacks_class=NotProvided, **kwargs) -> "CrossQConfig":
        super().callbacks(callbacks_class, **kwargs)
        self.callbacks_class = with_ddpg_callbacks(self.callbacks_class)
        return self

    @override(AlgorithmConfig)
    def validate(self) -> None:
        self.callbacks_class = with_ddpg_callbacks(self.callbacks_class)
        super().validate()
        check = SettingChecker(CrossQSettings.ALGORITHM)
        CrossQSettings.from_config(self, check)
        if self.lr is not None:
            check.error("lr", f"{self.lr!r}: CrossQ uses actor_lr, critic_lr and alpha_lr; "
                              "leave lr None")
        if (self.num_learners or 0) > 1:
            check.fail("num_learners", self.num_learners, "0 (local learner) or 1")
        if self.async_sampling is True and not self.in_evaluation:
            check_async_sampling(check, self.num_env_runners)
        if self.is_multi_agent:
            check.error("multi_agent", "CrossQ here is single-agent; remove the "
                                       "multi_agent() settings")
        check.done()

    @property
    def base_exploration_sigma(self) -> float:
        """The added noise's scale before any wind adaptation (read by DDPG's callback)."""
        return float(self.gaussian_sigma if self.exploration_noise == "gaussian"
                     else self.ou_sigma)

    @override(AlgorithmConfig)
    def get_default_rl_module_spec(self) -> RLModuleSpec:
        from algos.crossq.crossq_rl_module import CrossQTorchRLModule

        return RLModuleSpec(module_class=CrossQTorchRLModule)

    @override(AlgorithmConfig)
    def get_default_learner_class(self):
        from algos.crossq.crossq_learner import CrossQTorchLearner

        return CrossQTorchLearner

    @property
    def _model_config_auto_includes(self) -> Dict[str, Any]:
        return super()._model_config_auto_includes | {
            name: getattr(self, name) for name in MODULE_SETTINGS}

    @override(AlgorithmConfig)
    def build_module_to_env_connector(self, env=None, spaces=None):
        from ray.rllib.connectors.module_to_env import NormalizeAndClipActions

        pipeline = super().build_module_to_env_connector(env=env, spaces=spaces)
        # DDPG's noise connector after RLlib's sampling from the policy: uniform actions
        # during the random warm-up, the added (wind-adaptive) noise after it, on the
        # normalised action, before it is unsquashed to the env's bounds.
        noise = OUNoiseConnector(theta=self.ou_theta, sigma=self.base_exploration_sigma,
                                 dt=self.ou_dt, seed=self.seed, kind=self.exploration_noise)
        try:
            pipeline.insert_before(NormalizeAndClipActions, noise)
        except ValueError:
            pipeline.append(noise)
        return pipeline


class CrossQ(FlatReplayCheckpoints, Algorithm):
    """CrossQ / DroQ: the flat-replay off-policy loop around CrossQTorchLearner's update."""

    BUFFER_STATE_KEY = "crossq_replay_buffer"
    CREDIT_STATE_KEY = "crossq_update_credit"

    @classmethod
    @override(Algorithm)
    def get_default_config(cls) -> CrossQConfig:
        return CrossQConfig()

    @override(Algorithm)
    def setup(self, config: CrossQConfig) -> None:
        super().setup(config)
        cfg = self.config
        needed = {}
        if cfg.her:
            needed["fall_info_key"] = cfg.fall_info_key
        if cfg.adaptive_exploration:
            needed["wind_force_info_key"] = cfg.wind_force_info_key
        check_info_keys(self, needed, "CrossQ")
        seed = cfg.seed
        self.replay_buffer = HERTransitionReplayBuffer(
            cfg.replay_buffer_capacity,
            rng=np.random.default_rng(None if seed is None else np.random.SeedSequence(
                entropy=int(seed), spawn_key=(_BUFFER_STREAM,))),
            her=HERSettings.of(cfg),
        )
        # Fractional updates owed (algos.off_policy).
        self._update_credit = 0.0
        # Whether the env runners were told to act at random (random_warmup).
        self._random_actions_on = False

    def _set_random_warmup(self, sampled: int) -> None:
        cfg = self.config
        on = bool(cfg.random_warmup) and sampled < cfg.num_steps_sampled_before_learning_starts
        if on != self._random_actions_on:
            self.env_runner_group.foreach_env_runner(
                lambda runner, on=on: set_uniform_actions(runner, on), local_env_runner=True)
            self._random_actions_on = on

    @override(Algorithm)
    def training_step(self) -> None:
        cfg = self.config
        if cfg.random_warmup:
            self._set_random_warmup(sampled_lifetime(self))
        flat_replay_training_step(self, self.replay_buffer,
                                  updates_per_step=float(cfg.updates_per_step),
                                  batch_size=int(cfg.train_batch_size_per_learner),
                                  async_sampling=bool(cfg.async_sampling))
        self.metrics.log_value(HER_RELABELED_TRANSITIONS, self.replay_buffer.num_relabeled,
                               window=1)

    def flat_replay_buffer(self) -> HERTransitionReplayBuffer:
        return self.replay_buffer


def make_config(name: str = "crossq", **settings) -> CrossQConfig:
    """The CrossQConfig of algorithm ``name`` ("crossq", or "droq": DroQSettings' defaults)
    with ``settings`` applied; bad or unknown ones raise one SettingsError (a ValueError)
    listing them all."""
    return SETTINGS_OF[name].from_settings(settings).apply(CrossQConfig())
