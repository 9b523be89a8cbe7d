"""DDPG with wind-adaptive exploration and modified HER (the paper's method).

``make_config(**settings)`` is what the experiment runner calls (algos.registry). The
settings are DDPGConfig.training()'s keywords (their defaults: DDPGConfig.__init__; the
modified HER's: algos.replay.her.HERSettings) plus four of RLlib's: ``gamma``,
``grad_clip``, ``train_batch_size`` (RLlib's train_batch_size_per_learner) and
``rollout_fragment_length`` (an env-runner setting). ``SETTINGS`` lists them all.

The runner then sets environment, env runners, resources, seed and callbacks; DDPG keeps
its own callback when others are added (see ddpg.py's docstring).
"""
from __future__ import annotations

import inspect

from algos.ddpg.ddpg import DDPG, DDPG_CALLBACKS, DDPGConfig, with_ddpg_callbacks

#: make_config setting name -> DDPGConfig attribute (same name unless listed here).
_RENAMED = {"train_batch_size": "train_batch_size_per_learner"}
#: Settings applied through config.env_runners() instead of config.training().
_ENV_RUNNER_SETTINGS = {"rollout_fragment_length"}
#: RLlib settings DDPG takes from the experiment file besides its own training() keywords.
_RLLIB_SETTINGS = ("gamma", "grad_clip", "train_batch_size", "rollout_fragment_length")
#: Every setting make_config accepts: DDPGConfig.training()'s own keywords (their one home)
#: and _RLLIB_SETTINGS.
SETTINGS = tuple(
    name for name in inspect.signature(DDPGConfig.training).parameters
    if name not in ("self", "kwargs")
) + _RLLIB_SETTINGS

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
