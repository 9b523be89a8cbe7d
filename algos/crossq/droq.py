"""DroQ (Hiraoka et al. 2022): CrossQ's algorithm with DroQSettings' defaults (dropout and
LayerNorm in the critics, target networks, 20 updates per env step); ``name: droq`` in
experiment files."""
from algos.crossq.crossq import CrossQConfig
from algos.crossq.crossq import make_config as _make_config


def make_config(**settings) -> CrossQConfig:
    """DroQ's config: algos.crossq.settings.DroQSettings (DroQ's defaults) with the
    experiment's settings applied."""
    return _make_config("droq", **settings)
