"""Algorithms by the name an experiment YAML gives them.

Each entry's module provides ``make_config(**settings) -> ray.rllib AlgorithmConfig``, which
takes the algorithm's training settings (the YAML's ``algorithm.settings``) and raises
ValueError naming any setting it does not know. The runner then adds environment, env
runners, resources, seeds and callbacks. A new algorithm is one line in
:data:`ALGORITHM_MODULES` (the experiment schema's ``algorithms[].name`` takes its names from
here); an off-policy one builds on ``algos.off_policy`` and ``algos.flat_replay_learner``.
"""
from __future__ import annotations

import importlib

from algos.env_runner_group import pass_config_by_value

#: name in YAML -> module providing make_config
ALGORITHM_MODULES = {
    "ddpg": "algos.ddpg",
    "sac": "algos.sac",
    "a3c": "algos.a3c",
    "crossq": "algos.crossq",
    "droq": "algos.crossq.droq",
}


def known_algorithms() -> list[str]:
    return sorted(ALGORITHM_MODULES)


def build_algorithm_config(name: str, settings: dict | None = None):
    """The AlgorithmConfig of algorithm ``name`` with ``settings`` applied."""
    if name not in ALGORITHM_MODULES:
        raise ValueError(
            f"algorithm.name: unknown algorithm {name!r}; choose one of {known_algorithms()}"
        )
    module = importlib.import_module(ALGORITHM_MODULES[name])
    # The Algorithm built from it gives its remote env runners the config by value, so
    # that Ray can restart them (algos/env_runner_group.py).
    pass_config_by_value()
    return module.make_config(**(settings or {}))
