"""CrossQ (Bhatt et al., ICLR 2024): batch renormalisation in the critics, no target networks.

``make_config(**settings)`` is the registry's entry point for ``name: crossq``; ``name:
droq`` is ``algos.crossq.droq``. The settings, their defaults and docs:
``algos.crossq.settings.CrossQSettings`` (DroQ's: its subclass ``DroQSettings``).
"""
from algos.crossq.crossq import CrossQ, CrossQConfig
from algos.crossq.crossq import make_config as _make_config
from algos.crossq.settings import DROQ_PRESET, SETTINGS, CrossQSettings, DroQSettings


def make_config(**settings) -> CrossQConfig:
    """CrossQ's config with the experiment's ``algorithm.settings`` applied."""
    return _make_config("crossq", **settings)


__all__ = ["CrossQ", "CrossQConfig", "CrossQSettings", "DroQSettings", "DROQ_PRESET", "SETTINGS", "make_config"]
