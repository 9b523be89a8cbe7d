"""DDPG with wind-adaptive exploration and modified HER (the paper's method).

``make_config(**settings)`` is what the experiment runner calls (algos.registry). The
settings, with defaults (one home: DDPGConfig.__init__ / DDPGConfig.training docs):

    actor_hiddens=[400, 300], critic_hiddens=[400, 300], critic_layout="two_stream",
    actor_lr=1e-3, critic_lr=1e-3, actor_weight_decay=1e-5, critic_weight_decay=2e-4,
    gamma=0.99, tau=5e-3, train_batch_size=256, grad_clip=1.0, updates_per_step=1.0,
    twin_q=False, target_policy_noise=0.0, target_noise_clip=0.5, policy_delay=1,
    replay_buffer_capacity=1_000_000, num_steps_sampled_before_learning_starts=1000,
    random_warmup=False, store_buffer_in_checkpoints=True,
    her=False, her_window=20, her_bonus=10.0, fall_info_key=gustwind.info_keys.FELL,
    adaptive_exploration=False, exploration_noise="ou", gaussian_sigma=0.1, ou_theta=1.0,
    ou_sigma=0.1, ou_dt=0.025, ae_alpha=0.3, ae_force_threshold_n=0.35,
    wind_force_info_key=gustwind.info_keys.WIND_FORCE_N, rollout_fragment_length=64

The runner then sets environment, env runners, resources, seed and callbacks; DDPG keeps
its own callback when others are added (see ddpg.py's docstring).
"""
from __future__ import annotations

from algos.ddpg.ddpg import DDPG, DDPG_CALLBACKS, DDPGConfig, with_ddpg_callbacks

#: make_config setting name -> DDPGConfig attribute (same name unless listed here).
_RENAMED = {"train_batch_size": "train_batch_size_per_learner"}
#: Settings applied through config.env_runners() instead of config.training().
_ENV_RUNNER_SETTINGS = {"rollout_fragment_length"}
SETTINGS = (
    "actor_hiddens", "critic_hiddens", "critic_layout", "actor_lr", "critic_lr",
    "actor_weight_decay", "critic_weight_decay", "gamma", "tau", "train_batch_size", "grad_clip",
    "updates_per_step", "twin_q", "target_policy_noise", "target_noise_clip", "policy_delay",
    "replay_buffer_capacity", "num_steps_sampled_before_learning_starts", "random_warmup",
    "store_buffer_in_checkpoints", "her", "her_window", "her_bonus", "fall_info_key",
    "adaptive_exploration", "exploration_noise", "gaussian_sigma", "ou_theta", "ou_sigma",
    "ou_dt", "ae_alpha", "ae_force_threshold_n", "wind_force_info_key", "rollout_fragment_length",
)

_ALGO_NAME = "DDPG"


def make_config(**settings) -> DDPGConfig:
    """A DDPGConfig with ``settings`` applied; unknown names raise ValueError."""
    unknown = sorted(set(settings) - set(SETTINGS))
    if unknown:
        raise ValueError(
            f"algorithm.settings: unknown DDPG setting(s) {unknown}; known: {sorted(SETTINGS)}"
        )
    config = DDPGConfig()
    training = {_RENAMED.get(k, k): v for k, v in settings.items() if k not in _ENV_RUNNER_SETTINGS}
    config.training(**training)
    runner = {k: v for k, v in settings.items() if k in _ENV_RUNNER_SETTINGS}
    if runner:
        config.env_runners(**runner)
    return config


def _register() -> None:
    """Make ``tune.Tuner("DDPG", ...)`` work (RLlib 2.60 ships no DDPG of its own)."""
    from ray.tune.registry import register_trainable

    register_trainable(_ALGO_NAME, DDPG)


_register()

__all__ = ["DDPG", "DDPGConfig", "DDPG_CALLBACKS", "make_config", "with_ddpg_callbacks", "SETTINGS"]
