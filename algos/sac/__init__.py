"""RLlib's own SAC, configured from the same experiment settings as DDPG (paper section 3.4).

``make_config(**settings)`` is the registry's entry point (see ``algos/registry.py``).
"""
from algos.sac.sac import (  # noqa: F401
    GustSAC,
    GustSACConfig,
    SACSettings,
    make_config,
)
