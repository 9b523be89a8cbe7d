"""DDPG on RLlib's new API stack, with wind-adaptive exploration and the paper's HER.

Zhang et al. 2024, Algorithm 2. One algorithm, three switches: ``adaptive_exploration``
(section 2.6), ``her`` (section 2.3, Algorithm 1); reward reshaping is the env's. Defaults
are MathWorks' biped DDPG settings (docs: reference facts) where the paper gives none.

Files, one role each (RLlib's SAC as the model):
- ``ddpg.py`` (this): ``DDPGConfig`` (settings, ``validate()``) and ``DDPG`` (training_step).
- ``ddpg_rl_module.py``: the networks.  ``ddpg_learner.py``: the losses and updates.
- ``exploration.py``: the OU noise connector and the adaptive-exploration callback.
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

from typing import Any, Dict, Optional

import numpy as np

from ray.rllib.algorithms.algorithm import Algorithm
from ray.rllib.algorithms.algorithm_config import AlgorithmConfig, NotProvided
from ray.rllib.callbacks.callbacks import RLlibCallback
from ray.rllib.core.rl_module.rl_module import RLModuleSpec
from ray.rllib.utils.annotations import override

from algos.ddpg.exploration import (
    EXPLORATION_NOISES,
    AdaptiveExplorationCallback,
    OUNoiseConnector,
    set_uniform_actions,
)
from algos.metrics import HER_RELABELED_TRANSITIONS
from algos.off_policy import (
    FlatReplayCheckpoints,
    check_async_sampling,
    flat_replay_training_step,
    sampled_lifetime,
)
from algos.replay.her import HERSettings, check_her
from algos.replay.transition_buffer import HERTransitionReplayBuffer
from algos.settings import SettingChecker, check_info_keys, set_provided

# gustwind.info_keys is pure constants (no physics behind them): the one gustwind import
# algos may make. It gives the default info keys of the wind force and the fall flag.
from gustwind import info_keys as _info_keys

_DEFAULT_WIND_KEY = _info_keys.WIND_FORCE_N

#: The critic layouts (algos.ddpg.ddpg_rl_module.CRITIC_LAYOUTS; named here so that the
#: config validates without importing torch modules).
CRITIC_LAYOUT_NAMES = ("two_stream", "concat")

#: The bounds of DDPG's settings, by SettingChecker method (validate() adds the ranges,
#: the choices, the HER settings and the RLlib ones).
_BOUNDS = (
    ("positive", ("actor_lr", "critic_lr", "updates_per_step", "ou_theta", "ou_dt")),
    ("nonneg", ("num_steps_sampled_before_learning_starts", "actor_weight_decay",
                "critic_weight_decay", "target_policy_noise", "target_noise_clip",
                "gaussian_sigma", "ou_sigma", "ae_alpha", "ae_force_threshold_n")),
    ("positive_int", ("replay_buffer_capacity", "policy_delay")),
    ("boolean", ("twin_q", "random_warmup", "async_sampling", "store_buffer_in_checkpoints",
                 "adaptive_exploration")),
    ("hiddens", ("actor_hiddens", "critic_hiddens")),
    ("grad_clip", ("grad_clip",)),
)

#: DDPG's own callbacks; kept first in config.callbacks_class whatever else is added.
DDPG_CALLBACKS = (AdaptiveExplorationCallback,)


def with_ddpg_callbacks(callbacks_class) -> list:
    """``callbacks_class`` as a list with DDPG_CALLBACKS first (RLlib's no-op base dropped)."""
    given = [] if callbacks_class is None else (
        list(callbacks_class) if isinstance(callbacks_class, (list, tuple)) else [callbacks_class]
    )
    given = [c for c in given if c is not RLlibCallback and c not in DDPG_CALLBACKS]
    return list(DDPG_CALLBACKS) + given


class DDPGConfig(AlgorithmConfig):
    """Settings of DDPG. Every one is set through ``.training(...)``; see its docstring."""

    def __init__(self, algo_class=None):
        super().__init__(algo_class=algo_class or DDPG)
        # --- networks (paper 2.4, Figures 4-5) ---
        self.actor_hiddens = [400, 300]
        self.critic_hiddens = [400, 300]
        # --- optimisation (MathWorks biped DDPG) ---
        self.actor_lr = 1e-3
        self.critic_lr = 1e-3
        self.actor_weight_decay = 1e-5
        self.critic_weight_decay = 2e-4
        self.grad_clip = 1.0
        self.grad_clip_by = "global_norm"
        self.gamma = 0.99
        self.tau = 5e-3
        self.lr = None  # unused: actor_lr / critic_lr
        self.train_batch_size_per_learner = 256
        self.updates_per_step = 1.0
        self.async_sampling = False
        # --- TD3's changes to DDPG (Fujimoto et al. 2018), off by default (the paper's DDPG) ---
        self.twin_q = False
        self.critic_layout = "two_stream"
        self.target_policy_noise = 0.0
        self.target_noise_clip = 0.5
        self.policy_delay = 1
        # --- replay ---
        self.replay_buffer_capacity = 1_000_000
        self.num_steps_sampled_before_learning_starts = 1000
        self.store_buffer_in_checkpoints = True
        # --- modified HER (paper 2.3, Algorithm 1): algos.replay.her.HERSettings ---
        self.her = HERSettings.her
        self.her_window = HERSettings.her_window
        self.her_bonus = HERSettings.her_bonus
        self.fall_info_key = HERSettings.fall_info_key
        # --- exploration noise: OU (MathWorks: mean attraction 1, sigma 0.1, sample time Ts)
        #     or independent Gaussian per step (TD3, SB3) ---
        self.exploration_noise = "ou"
        self.random_warmup = False
        self.gaussian_sigma = 0.1
        self.ou_theta = 1.0
        self.ou_sigma = 0.1
        self.ou_dt = 0.025
        # --- wind-adaptive exploration (paper 2.6) ---
        self.adaptive_exploration = False
        self.ae_alpha = 0.3
        self.ae_force_threshold_n = 0.35
        self.wind_force_info_key = _DEFAULT_WIND_KEY
        # --- sampling / reporting ---
        self.rollout_fragment_length = 64
        self.min_sample_timesteps_per_iteration = 1000
        self.min_time_s_per_iteration = 0
        self.callbacks_class = with_ddpg_callbacks(None)

    @override(AlgorithmConfig)
    def training(
        self,
        *,
        actor_hiddens: Optional[list] = NotProvided,
        critic_hiddens: Optional[list] = NotProvided,
        actor_lr: Optional[float] = NotProvided,
        critic_lr: Optional[float] = NotProvided,
        actor_weight_decay: Optional[float] = NotProvided,
        critic_weight_decay: Optional[float] = NotProvided,
        tau: Optional[float] = NotProvided,
        updates_per_step: Optional[float] = NotProvided,
        async_sampling: Optional[bool] = NotProvided,
        twin_q: Optional[bool] = NotProvided,
        critic_layout: Optional[str] = NotProvided,
        target_policy_noise: Optional[float] = NotProvided,
        target_noise_clip: Optional[float] = NotProvided,
        policy_delay: Optional[int] = NotProvided,
        replay_buffer_capacity: Optional[int] = NotProvided,
        num_steps_sampled_before_learning_starts: Optional[int] = NotProvided,
        store_buffer_in_checkpoints: Optional[bool] = NotProvided,
        her: Optional[bool] = NotProvided,
        her_window: Optional[int] = NotProvided,
        her_bonus: Optional[float] = NotProvided,
        fall_info_key: Optional[str] = NotProvided,
        exploration_noise: Optional[str] = NotProvided,
        random_warmup: Optional[bool] = NotProvided,
        gaussian_sigma: Optional[float] = NotProvided,
        ou_theta: Optional[float] = NotProvided,
        ou_sigma: Optional[float] = NotProvided,
        ou_dt: Optional[float] = NotProvided,
        adaptive_exploration: Optional[bool] = NotProvided,
        ae_alpha: Optional[float] = NotProvided,
        ae_force_threshold_n: Optional[float] = NotProvided,
        wind_force_info_key: Optional[str] = NotProvided,
        **kwargs,
    ) -> "DDPGConfig":
        """DDPG settings (plus AlgorithmConfig.training's: gamma, grad_clip,
        train_batch_size_per_learner, ...).

        Args:
            actor_hiddens: Actor hidden layer sizes (ReLU), tanh output. Paper: [400, 300].
            critic_hiddens: Critic state-stream sizes; the action stream has the last size.
            actor_lr: Adam learning rate of the actor.
            critic_lr: Adam learning rate of the critic.
            actor_weight_decay: L2 weight decay of the actor (Adam weight_decay).
            critic_weight_decay: L2 weight decay of the critic.
            tau: Soft target update rate, target <- tau online + (1 - tau) target.
            updates_per_step: Gradient updates per sampled env step (training intensity).
            async_sampling: The remote env runners sample their next fragment while the
                learner updates on the last one (one trial on two cores; needs
                num_env_runners >= 1). The update-to-data ratio stays updates_per_step;
                a fragment's policy is at most one training step's updates old
                (algos.off_policy; the lag is logged).
            twin_q: Two critics, targets from their minimum (TD3's clipped double Q).
            critic_layout: "two_stream" (the paper's Figure 5 and MathWorks': obs through
                the hidden layers, the action through one layer, added before the last
                ReLU) or "concat" ([obs, action] through every layer: Fujimoto's, SB3's).
            target_policy_noise: Std of the Gaussian noise added to the target action
                (TD3's target-policy smoothing; normalised action units; 0 turns it off).
            target_noise_clip: That noise is clipped to +- this (TD3: 0.5).
            policy_delay: The actor and the target nets step every this many critic
                updates (TD3: 2; 1 is DDPG).
            replay_buffer_capacity: Transitions kept in the replay buffer.
            num_steps_sampled_before_learning_starts: Env steps before the first update.
            store_buffer_in_checkpoints: Save the replay buffer with checkpoints (default on,
                so a --resume continues with the experience it had).
            her, her_window, her_bonus, fall_info_key: the modified HER (paper 2.3);
                their docs, defaults and bounds are algos.replay.her.HERSettings'.
            exploration_noise: "ou" (temporally correlated, the paper's and MathWorks') or
                "gaussian" (independent per step, TD3's and SB3's).
            random_warmup: Until num_steps_sampled_before_learning_starts env steps exist,
                act uniformly at random in [-1, 1] instead of actor + noise (SB3's and
                Fujimoto's warm-up).
            gaussian_sigma: Std of the Gaussian exploration noise (normalised action units);
                the base scale that adaptive exploration raises when the noise is Gaussian.
            ou_theta: OU mean attraction, 1/s.
            ou_sigma: OU noise scale sigma_base (normalised action units / sqrt(s)).
            ou_dt: OU time step, s (the env's control step).
            adaptive_exploration: Wind-adaptive noise scale on/off (paper 2.6).
            ae_alpha: sigma increase per newton of wind force above the threshold, 1/N.
            ae_force_threshold_n: Wind force above which sigma grows, N.
            wind_force_info_key: Info key of the measured wind force (N, scalar or vector).
        """
        super().training(**kwargs)
        set_provided(
            self,
            actor_hiddens=actor_hiddens,
            critic_hiddens=critic_hiddens,
            actor_lr=actor_lr,
            critic_lr=critic_lr,
            actor_weight_decay=actor_weight_decay,
            critic_weight_decay=critic_weight_decay,
            tau=tau,
            updates_per_step=updates_per_step,
            async_sampling=async_sampling,
            twin_q=twin_q,
            critic_layout=critic_layout,
            target_policy_noise=target_policy_noise,
            target_noise_clip=target_noise_clip,
            policy_delay=policy_delay,
            replay_buffer_capacity=replay_buffer_capacity,
            num_steps_sampled_before_learning_starts=num_steps_sampled_before_learning_starts,
            store_buffer_in_checkpoints=store_buffer_in_checkpoints,
            her=her,
            her_window=her_window,
            her_bonus=her_bonus,
            fall_info_key=fall_info_key,
            exploration_noise=exploration_noise,
            random_warmup=random_warmup,
            gaussian_sigma=gaussian_sigma,
            ou_theta=ou_theta,
            ou_sigma=ou_sigma,
            ou_dt=ou_dt,
            adaptive_exploration=adaptive_exploration,
            ae_alpha=ae_alpha,
            ae_force_threshold_n=ae_force_threshold_n,
            wind_force_info_key=wind_force_info_key,
        )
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
        _check = SettingChecker("DDPG")
        for kind, names in _BOUNDS:
            for name in names:
                getattr(_check, kind)(name, getattr(self, name))
        _check.positive_int("train_batch_size_per_learner (train_batch_size)", self.train_batch_size_per_learner)
        _check.in_range("gamma", self.gamma, 0.0, 1.0)
        _check.in_range("tau", self.tau, 0.0, 1.0, low_open=True)
        _check.one_of("critic_layout", self.critic_layout, CRITIC_LAYOUT_NAMES)
        _check.one_of("exploration_noise", self.exploration_noise, EXPLORATION_NOISES)
        _check.string("wind_force_info_key", self.wind_force_info_key, "a string (an env info key)")
        check_her(_check, self)
        if self.lr is not None:
            _check.fail("lr", self.lr, "None; DDPG uses actor_lr and critic_lr")
        if (self.num_learners or 0) > 1:
            _check.fail("num_learners", self.num_learners, "0 (local learner) or 1")
        _check.done()
        if self.async_sampling and not self.in_evaluation:
            check_async_sampling(self.num_env_runners)
        if self.is_multi_agent:
            raise ValueError("multi_agent: DDPG here is single-agent; remove the multi_agent() settings")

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
        }

    @override(AlgorithmConfig)
    def build_module_to_env_connector(self, env=None, spaces=None):
        from ray.rllib.connectors.module_to_env import NormalizeAndClipActions

        pipeline = super().build_module_to_env_connector(env=env, spaces=spaces)
        noise = OUNoiseConnector(
            theta=self.ou_theta, sigma=self.base_exploration_sigma, dt=self.ou_dt,
            seed=self.seed, kind=self.exploration_noise,
        )
        # Noise goes on the normalised action, before it is unsquashed to the env's bounds.
        try:
            pipeline.insert_before(NormalizeAndClipActions, noise)
        except ValueError:
            pipeline.append(noise)
        return pipeline


class DDPG(FlatReplayCheckpoints, Algorithm):
    """Deep Deterministic Policy Gradient (Lillicrap et al. 2016; paper Algorithm 2)."""

    BUFFER_STATE_KEY = "ddpg_replay_buffer"
    CREDIT_STATE_KEY = "ddpg_update_credit"

    @classmethod
    @override(Algorithm)
    def get_default_config(cls) -> DDPGConfig:
        return DDPGConfig()

    def _check_info_keys(self) -> None:
        cfg = self.config
        needed = {}
        if cfg.her:
            needed["fall_info_key"] = cfg.fall_info_key
        if cfg.adaptive_exploration:
            needed["wind_force_info_key"] = cfg.wind_force_info_key
        check_info_keys(self, needed, "DDPG")

    @override(Algorithm)
    def setup(self, config: DDPGConfig) -> None:
        super().setup(config)
        self._check_info_keys()
        seed = self.config.seed
        buffer_rng = np.random.default_rng(
            None if seed is None else np.random.SeedSequence(entropy=int(seed), spawn_key=(1_000_003,))
        )
        self.replay_buffer = HERTransitionReplayBuffer(
            self.config.replay_buffer_capacity,
            rng=buffer_rng,
            her=HERSettings.of(self.config),
        )
        # Fractional updates owed (updates_per_step x new steps need not be whole).
        self._update_credit = 0.0
        # Whether the env runners were told to act at random (random_warmup).
        self._random_actions_on = False

    def _set_random_warmup(self, sampled: int) -> None:
        """Tell the env runners' noise connectors whether to act at random (warm-up)."""
        cfg = self.config
        on = bool(cfg.random_warmup) and sampled < cfg.num_steps_sampled_before_learning_starts
        if on == self._random_actions_on:
            return
        self.env_runner_group.foreach_env_runner(
            lambda runner, on=on: set_uniform_actions(runner, on), local_env_runner=True
        )
        self._random_actions_on = on

    @override(Algorithm)
    def training_step(self) -> None:
        cfg = self.config
        if cfg.random_warmup:
            self._set_random_warmup(sampled_lifetime(self))
        flat_replay_training_step(self, self.replay_buffer, updates_per_step=cfg.updates_per_step,
                                  batch_size=cfg.train_batch_size_per_learner,
                                  async_sampling=bool(cfg.async_sampling))
        self.metrics.log_value(HER_RELABELED_TRANSITIONS, self.replay_buffer.num_relabeled, window=1)

    # --- checkpoints: the replay buffer too (algos.off_policy.FlatReplayCheckpoints) -------
    def flat_replay_buffer(self) -> HERTransitionReplayBuffer:
        return self.replay_buffer
