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


from ray.rllib.algorithms.algorithm import Algorithm
from ray.rllib.algorithms.algorithm_config import AlgorithmConfig, NotProvided
from ray.rllib.core.rl_module.rl_module import RLModuleSpec
from ray.rllib.utils.annotations import override

from algos.crossq.settings import MODULE_SETTINGS, SETTINGS_OF, CrossQSettings
from algos.ddpg.ddpg import with_ddpg_callbacks
from algos.exploration import insert_exploration_noise
from algos.off_policy import FlatReplayAlgorithm, check_async_sampling
from algos.settings import SettingChecker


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
        # DDPG's noise connector after RLlib's sampling from the policy.
        return insert_exploration_noise(
            super().build_module_to_env_connector(env=env, spaces=spaces), self)


class CrossQ(FlatReplayAlgorithm, Algorithm):
    """CrossQ / DroQ: the flat-replay off-policy loop (algos.off_policy.FlatReplayAlgorithm)
    around CrossQTorchLearner's update."""

    ALGORITHM_NAME = "CrossQ"
    BUFFER_SEED_STREAM = 0xC2055
    BUFFER_STATE_KEY = "crossq_replay_buffer"
    CREDIT_STATE_KEY = "crossq_update_credit"

    @classmethod
    @override(Algorithm)
    def get_default_config(cls) -> CrossQConfig:
        return CrossQConfig()


def make_config(name: str = "crossq", **settings) -> CrossQConfig:
    """The CrossQConfig of algorithm ``name`` ("crossq", or "droq": DroQSettings' defaults)
    with ``settings`` applied; bad or unknown ones raise one SettingsError (a ValueError)
    listing them all."""
    return SETTINGS_OF[name].from_settings(settings).apply(CrossQConfig())
