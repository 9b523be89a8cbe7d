"""gustwind: a PyBullet biped walking in Ornstein-Uhlenbeck wind, as a Gymnasium env.

Importing this package registers ``gustwind/GustyBiped-v0`` with Gymnasium. It imports
numpy, gymnasium and pybullet only, never ray, torch or mlflow.
"""
from gymnasium.envs.registration import register, registry

from gustwind import info_keys

__all__ = ["ENV_ID", "GustyBipedEnv", "info_keys"]

#: The Gymnasium id of the env.
ENV_ID = "gustwind/GustyBiped-v0"

if ENV_ID not in registry:
    # An entry-point string keeps `import gustwind` free of PyBullet until an env is made.
    # No max_episode_steps: the env truncates itself after 400 steps and says so in info.
    register(id=ENV_ID, entry_point="gustwind.env:GustyBipedEnv")


def __getattr__(name):
    if name == "GustyBipedEnv":
        from gustwind.env import GustyBipedEnv
        return GustyBipedEnv
    raise AttributeError(f"module 'gustwind' has no attribute {name!r}")
