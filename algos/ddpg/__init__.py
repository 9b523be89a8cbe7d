"""DDPG with wind-adaptive exploration and modified HER (the paper's method).

``make_config(**settings)`` is what the experiment runner calls (algos.registry). The
settings are :class:`DDPGSettings`' (names, defaults, docs and bounds; the shared off-policy
ones are algos.off_policy.OffPolicySettings', the modified HER's algos.replay.her's);
``SETTINGS`` lists them all.

The runner then sets environment, env runners, resources, seed and callbacks; DDPG keeps
its own callback when others are added (see ddpg.py's docstring).
"""
from __future__ import annotations

from algos.ddpg.ddpg import DDPG, DDPG_CALLBACKS, DDPGConfig, DDPGSettings, with_ddpg_callbacks

#: Every setting make_config accepts.
SETTINGS = DDPGSettings.names()

_ALGO_NAME = "DDPG"


def make_config(**settings) -> DDPGConfig:
    """A DDPGConfig with ``settings`` applied; bad or unknown ones raise one SettingsError
    (a ValueError) listing them all."""
    return DDPGSettings.from_settings(settings).apply(DDPGConfig())


def _register() -> None:
    """Make ``tune.Tuner("DDPG", ...)`` work (RLlib 2.60 ships no DDPG of its own)."""
    from ray.tune.registry import register_trainable

    register_trainable(_ALGO_NAME, DDPG)


_register()

__all__ = ["DDPG", "DDPGConfig", "DDPGSettings", "DDPG_CALLBACKS", "make_config",
           "with_ddpg_callbacks", "SETTINGS"]
