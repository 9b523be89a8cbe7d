"""DDPG on RLlib's new API stack, with wind-adaptive exploration and the paper's HER.

Zhang et al. 2024, Algorithm 2. One algorithm, three switches: ``adaptive_exploration``
(section 2.6), ``her`` (section 2.3, Algorithm 1); reward reshaping is the env's. Defaults
are MathWorks' biped DDPG settings (docs: reference facts) where the paper gives none.

Files, one role each (RLlib's SAC as the model):
- ``ddpg.py`` (this): ``DDPGSettings`` (every setting: default, doc, bound), ``DDPGConfig``
  (the RLlib config that holds them, ``validate()``) and ``DDPG`` (the loop:
  ``algos.off_policy.FlatReplayAlgorithm``).
- ``ddpg_rl_module.py``: the networks.  ``ddpg_learner.py``: the losses and updates.
- ``algos/exploration.py`` (shared with CrossQ): the OU noise connector and the
  adaptive-exploration callback.
- ``algos/replay/``: the flat transition buffer with the modified HER rule.

One training_step is ``algos.off_policy.flat_replay_training_step`` (shared with SAC):
sample (actions = actor + noise from the connector, or uniform during a random warm-up),
store in the flat replay buffer (HER relabels falls), run ``updates_per_step`` x (new env
steps) updates through the Learner's ``update_from_arrays``, sync the actor weights.

Callbacks compose: RLlib 2.60's ``config.callbacks(callbacks_class=[A, B])`` stores the
list and every EnvRunner instantiates each class and calls them in list order
(``callbacks.utils.make_callback``). A plain call would *replace* DDPG's callback, so
``DDPGConfig.callbacks()`` (and ``validate()``, for direct assignment of
``callbacks_class``) keeps ``DDPG_CALLBACKS`` at the front of whatever list is given:
``config.callbacks(callbacks_class=[MyCallback])`` yields
``[AdaptiveExplorationCallback, MyCallback]``. The callback is always present; whether it
changes sigma is the ``adaptive_exploration`` switch.

Checkpoints: the learner (networks, targets, optimizers) and env-runner state are saved
by RLlib, and the filled part of the replay buffer too (``store_buffer_in_checkpoints``,
default on: 100k transitions of the 44-dim obs are about 40 MB a checkpoint, 1e6 about
0.4 GB). With it off a restored run refills an empty buffer and keeps learning
(learning-start is counted in lifetime env steps), but its learning curve dips (measured:
docs/results/README.md).

Limits: 0 or 1 Learner (``num_learners``); env-to-module connectors that change
observations are not seen by the buffer (it stores the env's raw observations).
"""
from __future__ import annotations

import inspect
from dataclasses import dataclass
from typing import Any, Dict

from ray.rllib.algorithms.algorithm import Algorithm
from ray.rllib.algorithms.algorithm_config import AlgorithmConfig, NotProvided
from ray.rllib.callbacks.callbacks import RLlibCallback
from ray.rllib.core.rl_module.rl_module import RLModuleSpec
from ray.rllib.utils.annotations import override

from algos.exploration import (
    EXPLORATION_NOISES,
    AdaptiveExplorationCallback,
    insert_exploration_noise,
)
from algos.off_policy import FlatReplayAlgorithm, OffPolicySettings, check_async_sampling
from algos.settings import SettingChecker, set_attributes, setting

# gustwind.info_keys is pure constants (no physics behind them): the one gustwind import
# algos may make. It gives the default info keys of the wind force and the fall flag.
from gustwind import info_keys as _info_keys

_DEFAULT_WIND_KEY = _info_keys.WIND_FORCE_N

#: The critic layouts (algos.ddpg.ddpg_rl_module.CRITIC_LAYOUTS; named here so that the
#: config validates without importing torch modules).
CRITIC_LAYOUT_NAMES = ("two_stream", "concat")

#: DDPG's own callbacks; kept first in config.callbacks_class whatever else is added.
DDPG_CALLBACKS = (AdaptiveExplorationCallback,)


def with_ddpg_callbacks(callbacks_class) -> list:
    """``callbacks_class`` as a list with DDPG_CALLBACKS first (RLlib's no-op base dropped)."""
    given = [] if callbacks_class is None else (
        list(callbacks_class) if isinstance(callbacks_class, (list, tuple)) else [callbacks_class]
    )
    given = [c for c in given if c is not RLlibCallback and c not in DDPG_CALLBACKS]
    return list(DDPG_CALLBACKS) + given


@dataclass(frozen=True)
class DDPGSettings(OffPolicySettings):
    """Every DDPG setting an experiment may give (``algorithm.settings``): the shared
    off-policy ones (algos.off_policy.OffPolicySettings: nets, learning rates, gamma, tau,
    grad_clip, batch, buffer, update ratio, HER) and DDPG's own below."""

    ALGORITHM = "DDPG"

    # --- optimisation (MathWorks biped DDPG) ---
    actor_weight_decay: float = setting(1e-5, "nonneg")
    """L2 weight decay of the actor (Adam weight_decay)."""
    critic_weight_decay: float = setting(2e-4, "nonneg")
    """L2 weight decay of the critic(s)."""
    # --- TD3's changes to DDPG (Fujimoto et al. 2018), off by default (the paper's DDPG) ---
    twin_q: bool = setting(False, "boolean")
    """Two critics, targets from their minimum (TD3's clipped double Q)."""
    critic_layout: str = setting("two_stream", "one_of", CRITIC_LAYOUT_NAMES)
    """"two_stream" (the paper's Figure 5 and MathWorks': obs through the hidden layers, the
    action through one layer, added before the last ReLU) or "concat" ([obs, action] through
    every layer: Fujimoto's, SB3's)."""
    target_policy_noise: float = setting(0.0, "nonneg")
    """Std of the Gaussian noise added to the target action (TD3's target-policy smoothing;
    normalised action units; 0 turns it off)."""
    target_noise_clip: float = setting(0.5, "nonneg")
    """That noise is clipped to +- this (TD3: 0.5)."""
    policy_delay: int = setting(1, "positive_int")
    """The actor and the target nets step every this many critic updates (TD3: 2; 1 is DDPG)."""
    # --- steadiness (issue 26: does training keep the walk?), off by default ---
    critic_layer_norm: bool = setting(False, "boolean")
    """LayerNorm after every hidden layer of the critic(s), before the ReLU (DroQ's, BRO's)."""
    policy_average_tau: float = setting(0.0, "in_range", 0.0, 1.0)
    """0: off. Else an averaged copy of the actor, moved toward it by this rate after every
    actor step (Polyak/EMA), is the deterministic policy: checkpoint tests, evaluation and
    export use it; exploration still acts with the online actor."""
    # --- exploration noise: OU (MathWorks: mean attraction 1, sigma 0.1, sample time Ts)
    #     or independent Gaussian per step (TD3, SB3) ---
    exploration_noise: str = setting("ou", "one_of", EXPLORATION_NOISES)
    """"ou" (temporally correlated, the paper's and MathWorks') or "gaussian" (independent per
    step, TD3's and SB3's)."""
    random_warmup: bool = setting(False, "boolean")
    """Until num_steps_sampled_before_learning_starts env steps exist, act uniformly at random
    in [-1, 1] instead of actor + noise (SB3's and Fujimoto's warm-up)."""
    gaussian_sigma: float = setting(0.1, "nonneg")
    """Std of the Gaussian exploration noise (normalised action units); the base scale that
    adaptive exploration raises when the noise is Gaussian."""
    ou_theta: float = setting(1.0, "positive")
    """OU mean attraction, 1/s."""
    ou_sigma: float = setting(0.1, "nonneg")
    """OU noise scale sigma_base (normalised action units / sqrt(s))."""
    ou_dt: float = setting(0.025, "positive")
    """OU time step, s (the env's control step)."""
    # --- wind-adaptive exploration (paper 2.6) ---
    adaptive_exploration: bool = setting(False, "boolean")
    """Wind-adaptive noise scale on/off (paper 2.6)."""
    ae_alpha: float = setting(0.3, "nonneg")
    """sigma increase per newton of wind force above the threshold, 1/N."""
    ae_force_threshold_n: float = setting(0.35, "nonneg")
    """Wind force above which sigma grows, N."""
    wind_force_info_key: str = setting(_DEFAULT_WIND_KEY, "info_key")
    """Info key of the measured wind force (N, scalar or vector)."""

    def apply(self, config: "DDPGConfig") -> "DDPGConfig":
        """The one path onto the RLlib config: every setting an attribute of its own."""
        set_attributes(config, self.rllib_attributes())
        return config


#: DDPG's config attributes that RLlib's AlgorithmConfig.training() does not know.
_OWN_ATTRIBUTES = frozenset(DDPGSettings().rllib_attributes()) - frozenset(
    inspect.signature(AlgorithmConfig.training).parameters)


class DDPGConfig(AlgorithmConfig):
    """DDPG's RLlib config: every :class:`DDPGSettings` setting is an attribute (defaults,
    docs and bounds: DDPGSettings), set through ``.training(...)`` or ``make_config``."""

    def __init__(self, algo_class=None):
        super().__init__(algo_class=algo_class or DDPG)
        DDPGSettings().apply(self)
        self.grad_clip_by = "global_norm"
        self.lr = None  # unused: actor_lr / critic_lr
        # --- sampling / reporting ---
        self.min_sample_timesteps_per_iteration = 1000
        self.min_time_s_per_iteration = 0
        self.callbacks_class = with_ddpg_callbacks(None)

    @override(AlgorithmConfig)
    def training(self, **kwargs) -> "DDPGConfig":
        """DDPG's settings (:class:`DDPGSettings`, under their config attribute names) and
        AlgorithmConfig.training's own (gamma, grad_clip, train_batch_size_per_learner, ...)."""
        own = {k: kwargs.pop(k) for k in list(kwargs) if k in _OWN_ATTRIBUTES}
        super().training(**kwargs)
        set_attributes(self, own)
        return self

    @override(AlgorithmConfig)
    def callbacks(self, callbacks_class=NotProvided, **kwargs) -> "DDPGConfig":
        super().callbacks(callbacks_class, **kwargs)
        self.callbacks_class = with_ddpg_callbacks(self.callbacks_class)
        return self

    @override(AlgorithmConfig)
    def validate(self) -> None:
        self.callbacks_class = with_ddpg_callbacks(self.callbacks_class)
        super().validate()
        check = SettingChecker("DDPG")
        DDPGSettings.from_config(self, check)
        if self.lr is not None:
            check.error("lr", f"{self.lr!r}: DDPG uses actor_lr and critic_lr; leave lr None")
        if (self.num_learners or 0) > 1:
            check.fail("num_learners", self.num_learners, "0 (local learner) or 1")
        if self.async_sampling is True and not self.in_evaluation:
            check_async_sampling(check, self.num_env_runners)
        if self.is_multi_agent:
            check.error("multi_agent", "DDPG here is single-agent; remove the multi_agent() settings")
        check.done()

    @property
    def base_exploration_sigma(self) -> float:
        """The exploration noise's scale before any wind adaptation."""
        return float(self.gaussian_sigma if self.exploration_noise == "gaussian" else self.ou_sigma)

    @override(AlgorithmConfig)
    def get_default_rl_module_spec(self) -> RLModuleSpec:
        from algos.ddpg.ddpg_rl_module import DDPGTorchRLModule

        return RLModuleSpec(module_class=DDPGTorchRLModule)

    @override(AlgorithmConfig)
    def get_default_learner_class(self):
        from algos.ddpg.ddpg_learner import DDPGTorchLearner

        return DDPGTorchLearner

    @property
    def _model_config_auto_includes(self) -> Dict[str, Any]:
        return super()._model_config_auto_includes | {
            "actor_hiddens": list(self.actor_hiddens),
            "critic_hiddens": list(self.critic_hiddens),
            "twin_q": bool(self.twin_q),
            "critic_layout": self.critic_layout,
            "critic_layer_norm": bool(self.critic_layer_norm),
            "policy_average": float(self.policy_average_tau) > 0.0,
        }

    @override(AlgorithmConfig)
    def build_module_to_env_connector(self, env=None, spaces=None):
        return insert_exploration_noise(
            super().build_module_to_env_connector(env=env, spaces=spaces), self)


class DDPG(FlatReplayAlgorithm, Algorithm):
    """Deep Deterministic Policy Gradient (Lillicrap et al. 2016; paper Algorithm 2): the
    flat-replay off-policy loop (algos.off_policy.FlatReplayAlgorithm) around
    DDPGTorchLearner's update."""

    ALGORITHM_NAME = "DDPG"
    BUFFER_SEED_STREAM = 1_000_003
    BUFFER_STATE_KEY = "ddpg_replay_buffer"
    CREDIT_STATE_KEY = "ddpg_update_credit"

    @classmethod
    @override(Algorithm)
    def get_default_config(cls) -> DDPGConfig:
        return DDPGConfig()
