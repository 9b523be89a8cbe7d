"""A3C on RLlib's new API stack (the paper's baseline, section 3.4).

``make_config(**settings)`` is the registry's entry point (see ``algos/registry.py``).
Files, one role each: ``a3c.py`` config + algorithm (asynchronous sampling loop),
``a3c_rl_module.py`` networks, ``a3c_learner.py`` loss, ``n_step_returns.py`` targets.
"""
from algos.a3c.a3c import (  # noqa: F401
    A3C,
    A3C_RESULTS,
    BATCHES_BY_RUNNER,
    NUM_UPDATES,
    POLICY_LAG_MAX,
    POLICY_LAG_MEAN,
    WEIGHTS_VERSION,
    A3CConfig,
    A3CSettings,
    make_config,
)
