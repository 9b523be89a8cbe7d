"""Experiment YAML files: load, validate, expand the grid into trials.

One home per setting: every field of an experiment file is a frozen dataclass field in
:mod:`gustrun.schema.spec`, with its type, default and a one-line doc; docs/experiments.md is
the reference built from them. The file is grouped by concern (TorchRL style)::

    name: paper                      # MLflow experiment name (default: the file's stem)
    env:       {wind_levels: [3, 4], reward: reshaped, settings: {max_torque_nm: 0.45}}
    algorithms:                      # the method axis of the grid
      - {name: ddpg, variants: [A, B, C, D], settings: {actor_lr: 1.0e-3}}
      - {name: sac, reward: standard}
    seeds: [0, 1, 2]                 # the seed axis
    budget:      {episodes: 5000}    # or {env_steps: ...}
    env_runners: {num_env_runners: 1, num_envs_per_env_runner: 1, num_cpus_per_env_runner: 1}
    resources:   {num_cpus_for_main_process: 1, max_concurrent_trials: null}
    checkpoint:  {every_iterations: 10, best: true}
    evaluation:  {episodes: 10, seed: 10000, video: true}
    tracking:    {log_per_episode: true}
    smoke:       {budget: {episodes: 3}, seeds: [0]}   # applied with `gustwind train --smoke`

Validation happens before Ray is touched: the file's own fields (types: the converter,
``convert.py``; the rules joining fields: ``checks.py``), the env settings with
``gustwind.config.make_config`` (no physics), the algorithm settings with each algorithm's
``make_config``. Every error is one line naming the file, the field and what is allowed, and
a file's errors come all at once (``load.py``, which also applies --smoke, --set and --only).

The package's four jobs, a file each: ``spec.py`` (the dataclasses, the grid and a trial's
TrialSpec), ``convert.py`` (YAML -> dataclasses), ``load.py`` (reading and overrides),
``checks.py`` (semantic checks). What callers use is imported here.
"""
from gustrun.schema.checks import check_component_settings
from gustrun.schema.load import apply_override, load_experiment, read_yaml
from gustrun.schema.spec import (
    ALGORITHM_NAMES,
    DDPG_VARIANTS,
    PER_TRIAL_RESOURCES,
    STATE_FILE,
    TEST_CHOSEN_SUBDIR,
    AlgorithmSpec,
    BudgetSpec,
    CheckpointSpec,
    EnvRunnersSpec,
    EnvSpec,
    ForceAdaptiveSpec,
    EvaluationSpec,
    Experiment,
    ExperimentError,
    Method,
    ResourcesSpec,
    TrackingSpec,
    Trial,
    TrialEnvSpec,
    TrialResourcesSpec,
    TrialSpec,
    budget_of,
    curriculum_level,
    curriculum_settings,
)

__all__ = [
    "ALGORITHM_NAMES", "DDPG_VARIANTS", "PER_TRIAL_RESOURCES", "STATE_FILE", "TEST_CHOSEN_SUBDIR",
    "AlgorithmSpec", "BudgetSpec", "CheckpointSpec", "EnvRunnersSpec", "EnvSpec", "EvaluationSpec", "Experiment",
    "ExperimentError", "ForceAdaptiveSpec", "Method", "ResourcesSpec", "TrackingSpec", "Trial", "TrialEnvSpec",
    "TrialResourcesSpec", "TrialSpec", "apply_override", "budget_of", "check_component_settings",
    "curriculum_level", "curriculum_settings", "load_experiment", "read_yaml",
]
