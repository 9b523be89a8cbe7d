"""A trial's RLlib AlgorithmConfig, built from its TrialSpec: the one home of what the
trainable (which trains with it), the tracker (which records it as ``rllib.*`` params) and
the runner (which checks that its resources fit the cluster) all need.

The algorithm's own settings come from its package (algos.registry); this adds the env
(gustwind's biped under :data:`ENV_NAME`), env runners, fault tolerance, resources, the seed,
the reporting window and the episode-metrics callback.
"""
from __future__ import annotations

from typing import Any

from algos.episode_metrics import EpisodeMetricsCallback
from gustrun.schema import TrialSpec

#: Name under which gustwind's env is registered with Tune (env creator below).
ENV_NAME = "gustwind-biped"
#: Window of the smoothed return, episodes (paper Figures 6-11: the dark line).
RETURN_WINDOW = 100


def make_env(env_config: dict):
    """Tune env creator: the biped with the trial's env settings (wind level, reward, ...).
    It runs in every env runner, on the thread that later runs the policy's forward pass,
    so it also flushes subnormal floats there (algos.subnormals)."""
    from algos.subnormals import flush_subnormals
    from gustwind.env import GustyBipedEnv

    flush_subnormals()

    return GustyBipedEnv(**dict(env_config))


def build_rllib_config(spec: TrialSpec):
    """The trial's full AlgorithmConfig (a few builds per trial in the driver; cheap enough
    to need no cache, docs/architecture.md)."""
    from ray.rllib.callbacks.callbacks import RLlibCallback
    from ray.tune.registry import register_env

    from algos.registry import build_algorithm_config

    register_env(ENV_NAME, make_env)
    config = build_algorithm_config(spec.algorithm, spec.algorithm_settings)
    if (spec.init_from and "random_warmup" not in spec.algorithm_settings
            and getattr(config, "random_warmup", False)):
        # A trained start (AlgorithmSpec.init) warms up with its own policy: uniform random
        # actions would fill the new buffer with falls.
        config.random_warmup = False
    if getattr(config, "mirror_augmentation", False):
        from gustwind.symmetry import mirror_maps

        config.mirror_maps = mirror_maps()  # the biped's left-right reflection
    config.environment(ENV_NAME, env_config={"wind_level": spec.wind_level,
                                             **spec.env.env_kwargs()})
    r = spec.env_runners
    config.env_runners(
        num_env_runners=int(r.num_env_runners),
        num_envs_per_env_runner=int(r.num_envs_per_env_runner),
        num_cpus_per_env_runner=r.num_cpus_per_env_runner,
    )
    config.fault_tolerance(
        restart_failed_env_runners=bool(r.restart_failed_env_runners),
        max_num_env_runner_restarts=int(r.max_num_env_runner_restarts),
        ignore_env_runner_failures=bool(r.ignore_env_runner_failures),
    )
    res = spec.resources
    config.resources(num_cpus_for_main_process=res.num_cpus_for_main_process)
    config.learners(
        num_learners=int(res.num_learners),
        num_cpus_per_learner=res.num_cpus_per_learner,
        num_gpus_per_learner=res.num_gpus_per_learner,
    )
    config.debugging(seed=int(spec.seed))
    reporting: dict[str, Any] = {"metrics_num_episodes_for_smoothing": RETURN_WINDOW}
    if spec.budget.iteration_env_steps:
        reporting["min_sample_timesteps_per_iteration"] = int(spec.budget.iteration_env_steps)
    config.reporting(**reporting)
    existing = config.callbacks_class
    existing = list(existing) if isinstance(existing, (list, tuple)) else [existing]
    existing = [c for c in existing if c is not None and c is not RLlibCallback]
    if EpisodeMetricsCallback not in existing:
        existing.append(EpisodeMetricsCallback)
    config.callbacks(callbacks_class=existing)
    return config
