"""Experiment YAML files: load, validate, expand the grid into trials.

One home per setting: every field of an experiment file is a dataclass field below, with its
type, default and a one-line doc; docs/experiments.md is the reference built from them.
The file is grouped by concern (TorchRL style)::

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

Validation happens before Ray is touched: the file's own fields here, the env settings with
``gustwind.config.make_config`` (no physics), the algorithm settings with each algorithm's
``make_config``. Every error is one line naming the file, the field and what is allowed.
"""
from __future__ import annotations

import copy
import difflib
import dataclasses
import os
import re
import typing
from dataclasses import dataclass, field
from typing import Any, Literal, Optional

import yaml

from algos.registry import ALGORITHM_MODULES

#: The algorithms an experiment may name (algos.registry's).
ALGORITHM_NAMES = tuple(ALGORITHM_MODULES)

#: The paper's DDPG variants (section 3.2) as switches: the env's reward and two DDPG
#: settings. A = standard DDPG, B = + reward reshaping, C = + adaptive exploration + HER,
#: D = all three (the proposed method).
DDPG_VARIANTS: dict[str, dict[str, Any]] = {
    "A": {"reward": "standard", "adaptive_exploration": False, "her": False},
    "B": {"reward": "reshaped", "adaptive_exploration": False, "her": False},
    "C": {"reward": "standard", "adaptive_exploration": True, "her": True},
    "D": {"reward": "reshaped", "adaptive_exploration": True, "her": True},
}
#: Algorithms that take `variants` (the variant table above is DDPG's).
VARIANT_ALGORITHMS = ("ddpg",)


class ExperimentError(ValueError):
    """An experiment file is malformed; the message names the file, the field and the fix."""


# --------------------------------------------------------------------------- groups --
@dataclass
class EnvSpec:
    """The environment: which wind levels (a grid axis), which reward, env settings."""

    wind_levels: list[int] = field(default_factory=lambda: [3])
    """Beaufort wind levels to train at, 0..12 (paper: 3, 4, 5, 6); one trial per level."""
    reward: Literal["standard", "standard_10joint", "reshaped"] = "reshaped"
    """The env's reward (paper 2.5); a DDPG variant or an algorithm's `reward` overrides it."""
    settings: dict[str, Any] = field(default_factory=dict)
    """Overrides of gustwind.config fields by name (e.g. max_torque_nm: 0.45), SI units."""
    wind_curriculum: Optional[list] = None
    """Training wind that grows: [[env_steps, level], ...], e.g. [[0, 3], [50000, 4],
    [100000, 6]]; from a trial's env step N on, its new training episodes blow at the level
    of the last stage at or before N. Starts at 0 with env.wind_levels' one level. The best
    checkpoint (the one tested after training) is ranked within the last stage reached."""


@dataclass
class AlgorithmSpec:
    """One entry of the method axis: an algorithm, optionally its variants, its settings."""

    name: Literal[ALGORITHM_NAMES] = "ddpg"
    """Algorithm (algos.registry: a new algorithm is one line there)."""
    variants: Optional[list[str]] = None
    """DDPG only: paper variants A-D (each one method of the grid); null = settings as given."""
    label: Optional[str] = None
    """Method name in runs and the report (default: name, or name-variant, e.g. ddpg-D)."""
    reward: Optional[Literal["standard", "standard_10joint", "reshaped"]] = None
    """Env reward for this algorithm (default: env.reward; a variant sets its own)."""
    settings: dict[str, Any] = field(default_factory=dict)
    """The algorithm's make_config settings (algos/<name>/ documents them)."""
    env_runners: Optional[dict[str, Any]] = None
    """Overrides of the top-level env_runners group for this algorithm (e.g. A3C needs >= 1)."""
    resources: Optional[dict[str, Any]] = None
    """Overrides of the per-trial resources fields (num_cpus_for_main_process and the
    learner fields) for this algorithm."""


@dataclass
class BudgetSpec:
    """How long each trial trains: give exactly one of episodes and env_steps."""

    episodes: Optional[int] = None
    """Stop after this many completed training episodes (paper: 5000)."""
    env_steps: Optional[int] = None
    """Stop after this many sampled env steps (0.025 s each)."""
    iteration_env_steps: Optional[int] = None
    """Env steps per training iteration (RLlib min_sample_timesteps_per_iteration): how often
    results are tracked, checkpoints taken and the budget checked; null = the algorithm's."""


@dataclass
class EnvRunnersSpec:
    """RLlib env runners per trial (AlgorithmConfig.env_runners)."""

    num_env_runners: int = 0
    """Remote sampling actors per trial; 0 samples in the trial's main process (A3C needs >= 1)."""
    num_envs_per_env_runner: int = 1
    """Vectorised env copies per runner."""
    num_cpus_per_env_runner: float = 1.0
    """CPUs reserved per remote env runner."""
    restart_failed_env_runners: bool = True
    """Restart a remote env runner whose process died and keep training (fault tolerance)."""
    max_num_env_runner_restarts: int = 1000
    """Most restarts of any one env runner before the trial fails."""
    ignore_env_runner_failures: bool = False
    """Train on with the surviving env runners instead of restarting the failed one."""


@dataclass
class ResourcesSpec:
    """Ray resources per trial and for the whole experiment."""

    num_cpus_for_main_process: float = 1.0
    """CPUs reserved for each trial's main process (which also runs the learner when
    num_learners is 0)."""
    num_learners: int = 0
    """Remote learner actors per trial (RLlib config.learners); 0 = learn in the main process."""
    num_cpus_per_learner: float = 1.0
    """CPUs reserved per remote learner (ignored when num_learners is 0)."""
    num_gpus_per_learner: float = 0.0
    """GPUs per learner; > 0 puts the networks' updates on a GPU node (with num_learners 0, on
    the main process's node)."""
    max_concurrent_trials: Optional[int] = None
    """Most trials running at once; null = as many as the cluster fits."""
    local_num_cpus: Optional[int] = None
    """CPUs of the fresh local Ray started by --local (null = all of this machine's)."""


#: ResourcesSpec fields that apply to each trial (and that an algorithm entry may override).
PER_TRIAL_RESOURCES = ("num_cpus_for_main_process", "num_learners", "num_cpus_per_learner",
                       "num_gpus_per_learner")


@dataclass
class CheckpointSpec:
    """Trial checkpoints (Tune): periodic ones for --resume, the best one for testing."""

    every_iterations: int = 10
    """Checkpoint every this many training iterations (what --resume restarts from); 0 = off."""
    best: bool = True
    """Also checkpoint whenever the 100-episode mean return reaches a new best (paper 3.2:
    the best attempt is the one tested); the best and the latest are kept."""
    select: str = "return"
    """What "best" means: "return", the 100-episode mean training return (the paper's; with
    exploration noise and falls); "test", the mean return of test_episodes deterministic
    episodes run at every periodic checkpoint (at the trial's wind level, a curriculum's
    last; seeds 20000 on, apart from the evaluation's), logged as checkpoint_test/*."""
    test_episodes: int = 3
    """Deterministic episodes per periodic checkpoint with select: test (at most 400 env
    steps each, without gradient updates)."""


@dataclass
class EvaluationSpec:
    """The paper's test of each trial's best checkpoint after training (section 3.2, Fig. 12)."""

    episodes: int = 10
    """Deterministic-policy episodes of 10 s at the trial's wind level; 0 = no evaluation."""
    seed: int = 10_000
    """Seed of the first evaluation episode (episode i uses seed + i)."""
    video: bool = True
    """Record one evaluation episode as an mp4 artifact."""
    wind_levels: Optional[list[int]] = None
    """Also test the best checkpoint at these Beaufort levels (Figure 12 from a grid trained at
    one level); metrics ``eval/level<L>/...`` beside ``eval/...`` at the trial's own level."""


@dataclass
class TrackingSpec:
    """What goes to MLflow (the URI itself comes from --tracking-uri / MLFLOW_TRACKING_URI)."""

    experiment_name: Optional[str] = None
    """MLflow experiment name (default: the experiment's `name`)."""
    log_per_episode: bool = True
    """Log each episode's return, length and distance at step = episode (raw curves)."""


@dataclass
class Experiment:
    """A whole experiment file, validated; `trials()` expands its grid."""

    name: str = ""
    """Experiment name: MLflow experiment and Tune directory (default: the file's stem)."""
    description: str = ""
    """Free text, logged as the parent run's description."""
    env: EnvSpec = field(default_factory=EnvSpec)
    algorithms: list[AlgorithmSpec] = field(default_factory=list)
    """The methods to train (grid axis); at least one."""
    seeds: list[int] = field(default_factory=lambda: [0])
    """Seeds (grid axis); each seeds RLlib, the env runners and the envs."""
    budget: BudgetSpec = field(default_factory=BudgetSpec)
    env_runners: EnvRunnersSpec = field(default_factory=EnvRunnersSpec)
    resources: ResourcesSpec = field(default_factory=ResourcesSpec)
    checkpoint: CheckpointSpec = field(default_factory=CheckpointSpec)
    evaluation: EvaluationSpec = field(default_factory=EvaluationSpec)
    tracking: TrackingSpec = field(default_factory=TrackingSpec)
    smoke: Optional[dict[str, Any]] = None
    """Overrides (any of the fields above, deep-merged) applied with --smoke: the same grid
    shape on a budget a laptop runs in minutes."""
    path: str = ""
    """The file it came from (set by load_experiment)."""

    @property
    def experiment_name(self) -> str:
        return self.tracking.experiment_name or self.name

    def methods(self) -> list["Method"]:
        out = []
        for i, algo in enumerate(self.algorithms):
            for variant in algo.variants or [None]:
                settings = dict(algo.settings)
                reward = algo.reward or self.env.reward
                if variant is not None:
                    switches = dict(DDPG_VARIANTS[variant])
                    reward = switches.pop("reward")
                    settings.update(switches)
                label = algo.label or (f"{algo.name}-{variant}" if variant else algo.name)
                if algo.label and variant:
                    label = f"{algo.label}-{variant}"
                runners = dataclasses.replace(self.env_runners, **(algo.env_runners or {}))
                resources = {key: (algo.resources or {}).get(key, getattr(self.resources, key))
                             for key in PER_TRIAL_RESOURCES}
                out.append(Method(label, algo.name, variant, reward, settings, runners,
                                  resources, f"algorithms[{i}]"))
        return out

    def trials(self) -> list["Trial"]:
        """The grid: methods x wind levels x seeds, in that nesting order."""
        return [
            Trial(self, m, level, seed)
            for m in self.methods() for level in self.env.wind_levels for seed in self.seeds
        ]


@dataclass(frozen=True)
class Method:
    """One trained method of the grid (an algorithm, maybe a DDPG variant)."""

    label: str
    algorithm: str
    variant: Optional[str]
    reward: str
    settings: dict
    env_runners: EnvRunnersSpec
    resources: dict  # the PER_TRIAL_RESOURCES fields, with this algorithm's overrides
    where: str  # the YAML field it came from, for errors


@dataclass(frozen=True)
class Trial:
    """One cell of the grid: a method at one wind level with one seed."""

    experiment: Experiment
    method: Method
    wind_level: int
    seed: int

    @property
    def name(self) -> str:
        """Filesystem- and Tune-safe name, e.g. ``ddpg-D_wind3_seed0``."""
        return f"{self.method.label}_wind{self.wind_level}_seed{self.seed}"

    @property
    def run_name(self) -> str:
        """MLflow run name a person can read: ``ddpg-D / wind 3 / seed 0``."""
        return f"{self.method.label} / wind {self.wind_level} / seed {self.seed}"

    def spec(self) -> dict:
        """The trial's full resolved settings as plain data (Tune param_space, MLflow params)."""
        e = self.experiment
        return {
            "experiment": e.name,
            "trial": self.name,
            "method": self.method.label,
            "algorithm": self.method.algorithm,
            "variant": self.method.variant or "",
            "wind_level": self.wind_level,
            "seed": self.seed,
            # The profile is always recorded, so the run still means the same robot if
            # the default changes (stored_env_settings).
            "env": {"reward": self.method.reward,
                    "settings": {"profile": _default_profile(), **e.env.settings},
                    **({"wind_curriculum": [list(s) for s in e.env.wind_curriculum]}
                       if e.env.wind_curriculum else {})},
            "algorithm_settings": dict(self.method.settings),
            "budget": dataclasses.asdict(e.budget),
            "env_runners": dataclasses.asdict(self.method.env_runners),
            "resources": dict(self.method.resources),
            "checkpoint": dataclasses.asdict(e.checkpoint),
            "evaluation": dataclasses.asdict(e.evaluation),
            "tracking": dataclasses.asdict(e.tracking),
        }


def _default_profile() -> str:
    from gustwind.config import EnvConfig  # pure dataclasses, no PyBullet

    return EnvConfig.profile


# ---------------------------------------------------------------- generic checking --
def _describe(tp) -> str:
    origin = typing.get_origin(tp)
    if tp is int:
        return "an integer"
    if tp is float:
        return "a number"
    if tp is bool:
        return "true or false"
    if tp is str:
        return "a string"
    if origin is Literal:
        return "one of " + ", ".join(repr(a) for a in typing.get_args(tp))
    if origin is typing.Union:
        inner = [a for a in typing.get_args(tp) if a is not type(None)]
        return _describe(inner[0]) + " or null"
    if origin is list:
        (inner,) = typing.get_args(tp)
        return f"a list of {_describe(inner).replace('an ', '').replace('a ', '')}s"
    if origin is dict:
        return "a mapping"
    if dataclasses.is_dataclass(tp):
        return "a mapping"
    return str(tp)


def _convert(value, tp, where: str, err):
    """Check ``value`` against annotation ``tp``; return it (dataclasses built)."""
    origin = typing.get_origin(tp)
    if origin is typing.Union:
        if value is None:
            return None
        inner = [a for a in typing.get_args(tp) if a is not type(None)]
        return _convert(value, inner[0], where, err)
    if dataclasses.is_dataclass(tp):
        if not isinstance(value, dict):
            err(where, f"expected a mapping of {sorted(f.name for f in dataclasses.fields(tp))}, "
                       f"got {value!r}")
            return tp()
        return _build(tp, value, where, err)
    ok = True
    if tp is bool:
        ok = isinstance(value, bool)
    elif tp is int:
        ok = isinstance(value, int) and not isinstance(value, bool)
    elif tp is float:
        ok = isinstance(value, (int, float)) and not isinstance(value, bool)
        value = float(value) if ok else value
    elif tp is str:
        ok = isinstance(value, str)
    elif origin is Literal:
        ok = value in typing.get_args(tp)
    elif origin is list:
        if not isinstance(value, list):
            ok = False
        else:
            (inner,) = typing.get_args(tp)
            return [_convert(v, inner, f"{where}[{i}]", err) for i, v in enumerate(value)]
    elif origin is dict:
        ok = isinstance(value, dict)
        if ok:
            for k in value:
                if not isinstance(k, str):
                    err(where, f"keys must be strings, got {k!r}")
            value = dict(value)
    if not ok:
        err(where, f"expected {_describe(tp)}, got {value!r}")
    return value


def _build(cls, data: dict, prefix: str, err):
    hints = typing.get_type_hints(cls)
    names = [f.name for f in dataclasses.fields(cls) if f.name != "path"]
    for key in data:
        if key not in names:
            where = f"{prefix}.{key}" if prefix else str(key)
            close = difflib.get_close_matches(str(key), names, n=1)
            hint = f"did you mean {close[0]!r}? " if close else ""
            err(where, f"unknown field; {hint}allowed here: {', '.join(names)}")
    kwargs = {}
    for name in names:
        if name in data:
            where = f"{prefix}.{name}" if prefix else name
            kwargs[name] = _convert(data[name], hints[name], where, err)
    return cls(**kwargs)


def _deep_merge(base: dict, override: dict) -> dict:
    out = copy.deepcopy(base)
    for k, v in override.items():
        if isinstance(v, dict) and isinstance(out.get(k), dict):
            out[k] = _deep_merge(out[k], v)
        else:
            out[k] = copy.deepcopy(v)
    return out


# ---------------------------------------------------------------------- loading --
class _Loader(yaml.SafeLoader):
    """PyYAML's safe loader, plus: numbers the way YAML 1.2 (and people) write them, so
    ``1e-3`` and ``1e6`` are floats, not strings (YAML 1.1 wants ``1.0e-3``); and a key that
    appears twice in one mapping is an error instead of silently keeping the last."""


_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"""^(?:[-+]?(?:[0-9][0-9_]*)(?:\.[0-9_]*)?(?:[eE][-+]?[0-9]+)
                |[-+]?\.[0-9_]+(?:[eE][-+]?[0-9]+)?
                |[-+]?[0-9][0-9_]*\.[0-9_]*
                |[-+]?\.(?:inf|Inf|INF)
                |\.(?:nan|NaN|NAN))$""", re.X),
    list("-+0123456789."),
)


class DuplicateKeyError(yaml.YAMLError):
    def __init__(self, key, mark):
        self.problem = f"duplicate key {key!r} (each key may appear once; remove one)"
        self.problem_mark = mark

    def __str__(self):
        return self.problem


def _construct_mapping(loader, node, deep=False):
    """A mapping whose own keys are distinct. Keys a merge (``<<: *anchor``) brings in may
    be overridden, as YAML defines merges: only the keys written in this mapping count."""
    seen = set()
    for key_node, _ in node.value:
        if key_node.tag == "tag:yaml.org,2002:merge":
            continue
        key = loader.construct_object(key_node, deep=deep)
        if key in seen:
            raise DuplicateKeyError(key, key_node.start_mark)
        seen.add(key)
    return yaml.SafeLoader.construct_mapping(loader, node, deep=deep)


_Loader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_mapping)


def read_yaml(path: str):
    """The YAML document in ``path`` read with :class:`_Loader` (raises yaml.YAMLError)."""
    with open(path) as f:
        return yaml.load(f, Loader=_Loader)


_PATH_TOKEN = re.compile(r"([A-Za-z_][A-Za-z0-9_]*)|\[(\d+)\]")


def apply_override(data: dict, assignment: str) -> None:
    """Apply ``--set path.to.field=value`` to the file's data, in place.

    The path is dotted field names with ``[i]`` list indexes
    (``algorithms[0].settings.ou_sigma``); missing mappings on the way are created. The value
    is read as YAML (``0.03``, ``true``, ``[3, 4]``, ``{a: 1}``), so the schema then checks
    its type like any value in the file."""
    path, sep, text = assignment.partition("=")
    if not sep or not path.strip():
        raise ExperimentError(f"--set {assignment!r}: expected path.to.field=value, e.g. "
                              "algorithms[0].settings.ou_sigma=0.03")
    tokens, pos = [], 0
    path = path.strip()
    while pos < len(path):
        if path[pos] == ".":
            pos += 1
        m = _PATH_TOKEN.match(path, pos)
        if not m:
            raise ExperimentError(f"--set {assignment!r}: cannot read the path at {path[pos:]!r}")
        tokens.append(m.group(1) if m.group(1) is not None else int(m.group(2)))
        pos = m.end()
    try:
        value = yaml.load(text, Loader=_Loader)
    except yaml.YAMLError as e:
        raise ExperimentError(f"--set {assignment!r}: the value is not valid YAML ({e})") from None
    node = data
    for i, token in enumerate(tokens):
        last = i == len(tokens) - 1
        shown = path.split("=")[0]
        if isinstance(token, int):
            if not isinstance(node, list) or not -len(node) <= token < len(node):
                raise ExperimentError(f"--set {shown}: no item [{token}] there "
                                      f"({'a list of ' + str(len(node)) if isinstance(node, list) else 'not a list'})")
        elif not isinstance(node, dict):
            raise ExperimentError(f"--set {shown}: {token!r} is inside a value that is not a mapping")
        if last:
            node[token] = value
        else:
            if isinstance(token, str) and token not in node:
                node[token] = {}
            node = node[token]


def _apply_only(exp: "Experiment", only: list[str], err) -> None:
    """Keep the trials that match every ``--only key=value`` filter (method, level, seed)."""
    wanted: dict[str, set[str]] = {}
    for item in only:
        key, sep, value = item.partition("=")
        if not sep or key not in ("method", "level", "seed"):
            err("--only", f"{item!r}: expected method=LABEL, level=L or seed=S")
            return
        wanted.setdefault(key, set()).update(v.strip() for v in value.split(","))
    if "level" in wanted:
        exp.env.wind_levels = [lv for lv in exp.env.wind_levels if str(lv) in wanted["level"]]
        if not exp.env.wind_levels:
            err("--only level", f"none of {sorted(wanted['level'])} is in env.wind_levels")
    if "seed" in wanted:
        exp.seeds = [sd for sd in exp.seeds if str(sd) in wanted["seed"]]
        if not exp.seeds:
            err("--only seed", f"none of {sorted(wanted['seed'])} is in seeds")
    if "method" in wanted:
        labels = [m.label for m in exp.methods()]
        unknown = sorted(wanted["method"] - set(labels))
        if unknown:
            err("--only method", f"{unknown} not in this file's methods {labels}")
            return
        kept = []
        for algo in exp.algorithms:
            variants = algo.variants
            if variants:
                base = algo.label or algo.name
                variants = [v for v in variants if f"{base}-{v}" in wanted["method"]]
                if variants:
                    kept.append(dataclasses.replace(algo, variants=variants))
            elif (algo.label or algo.name) in wanted["method"]:
                kept.append(algo)
        exp.algorithms = kept


def load_experiment(path: str, *, smoke: bool = False, check_settings: bool = True,
                    overrides: tuple = (), seeds: Optional[list] = None,
                    only: tuple = ()) -> Experiment:
    """Read, validate and return the experiment in ``path``.

    ``smoke`` applies the file's ``smoke:`` overrides first (gustwind train --smoke); then
    ``overrides``, ``--set path=value`` assignments, change the data, ``seeds`` (``--seed``)
    replaces its seeds and ``only`` (``--only key=value``) keeps part of the grid, so the
    command line has the last word; all are validated like the file itself.
    ``check_settings`` also validates env settings and algorithm settings by building their
    configs (imports RLlib, starts nothing). Raises ExperimentError.
    """
    shown = os.path.relpath(path) if not os.path.isabs(path) or path.startswith(os.getcwd()) else path

    errors: list[str] = []

    def err(where: str, message: str):
        line = f"{shown}: {where}: {message}"
        if line not in errors:  # one fault seen by several grid cells is reported once
            errors.append(line)

    def flush():
        """Raise every error found so far, one line each."""
        if errors:
            if len(errors) == 1:
                raise ExperimentError(errors[0])
            raise ExperimentError(f"{len(errors)} errors:\n" + "\n".join(errors))

    if not os.path.isfile(path):
        raise ExperimentError(f"{shown}: no such experiment file")
    try:
        data = read_yaml(path)
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        line = f"line {mark.line + 1}" if mark else "YAML"
        raise ExperimentError(f"{shown}: {line}: not valid YAML ({getattr(e, 'problem', e)})") from None
    if data is None:
        raise ExperimentError(f"{shown}: the file is empty; an experiment needs at least "
                              "algorithms and budget (see experiments/smoke.yaml)")
    if not isinstance(data, dict):
        raise ExperimentError(f"{shown}: the file must be a mapping of {_top_fields()}, got {data!r}")
    if "local" in data:
        raise ExperimentError(f"{shown}: local: the small-budget block is now called smoke: "
                              "(applied with gustwind train --smoke; --local only starts a "
                              "fresh local Ray): rename it")
    if smoke and isinstance(data.get("smoke"), dict):
        block = data["smoke"]
        if "smoke" in block:
            err("smoke.smoke", "unknown field; smoke overrides cannot nest")
        data = _deep_merge({k: v for k, v in data.items() if k != "smoke"}, block)
        data["smoke"] = block
    for assignment in overrides:
        apply_override(data, assignment)
    if seeds:
        data["seeds"] = list(seeds)
    exp = _build(Experiment, data, "", err)
    exp.path = path
    if not exp.name:
        exp.name = os.path.splitext(os.path.basename(path))[0]
    if isinstance(exp.smoke, dict):  # the overrides must be valid fields too
        _build(Experiment, {k: v for k, v in exp.smoke.items() if k != "smoke"}, "smoke", err)
    try:
        _check_semantics(exp, err)
        flush()
        if only:
            _apply_only(exp, list(only), err)
    except (KeyError, IndexError, TypeError, ValueError, AttributeError):
        if not errors:  # a check tripped over an error it should have reported: a bug
            raise
    flush()
    if check_settings:
        check_component_settings(exp, err)
        flush()
    return exp


def _top_fields() -> str:
    return ", ".join(f.name for f in dataclasses.fields(Experiment) if f.name != "path")


def _check_curriculum(exp: Experiment, err, check_wind_level) -> None:
    stages = exp.env.wind_curriculum
    where = "env.wind_curriculum"
    example = "e.g. [[0, 3], [50000, 4], [100000, 6]]"
    if not stages:
        err(where, f"give at least one [env_steps, level] stage, {example}, or leave it out")
        return
    last = -1
    for i, stage in enumerate(stages):
        if (not isinstance(stage, (list, tuple)) or len(stage) != 2
                or not all(isinstance(v, int) and not isinstance(v, bool) for v in stage)):
            err(f"{where}[{i}]", f"expected [env_steps, level] (two integers), got {stage!r}")
            return
        steps, level = stage
        try:
            check_wind_level(level, "the level")
        except ValueError as e:
            err(f"{where}[{i}]", str(e))
        if steps <= last:
            err(f"{where}[{i}]", f"env_steps must grow from stage to stage, got {steps} after {last}")
        last = steps
    if stages[0][0] != 0:
        err(f"{where}[0]", f"the first stage starts at 0 env steps, got {stages[0][0]}")
    if list(exp.env.wind_levels) != [stages[0][1]]:
        err("env.wind_levels", f"with a wind_curriculum, the one level it starts at: "
                               f"[{stages[0][1]}], got {exp.env.wind_levels}")


def curriculum_level(stages, env_steps: int):
    """The curriculum's level at ``env_steps`` (None without a curriculum)."""
    if not stages:
        return None
    level = stages[0][1]
    for steps, stage_level in stages:
        if env_steps >= steps:
            level = stage_level
    return int(level)


def _check_semantics(exp: Experiment, err) -> None:
    from gustwind.config import check_wind_level  # pure dataclasses, no PyBullet

    if not exp.name.replace("-", "").replace("_", "").replace(".", "").isalnum():
        err("name", f"use letters, digits, '-', '_' or '.', got {exp.name!r}")
    if not exp.env.wind_levels:
        err("env.wind_levels", "empty grid: give at least one Beaufort level, e.g. [3]")
    for i, level in enumerate(exp.env.wind_levels):
        try:
            check_wind_level(level, "the level")
        except ValueError as e:
            err(f"env.wind_levels[{i}]", str(e))
    if len(set(exp.env.wind_levels)) != len(exp.env.wind_levels):
        err("env.wind_levels", f"duplicate levels in {exp.env.wind_levels}")
    if exp.env.wind_curriculum is not None:
        _check_curriculum(exp, err, check_wind_level)
    if not exp.algorithms:
        err("algorithms", "empty grid: give at least one algorithm, e.g. [{name: ddpg}]")
    if not exp.seeds:
        err("seeds", "empty grid: give at least one seed, e.g. [0]")
    if len(set(exp.seeds)) != len(exp.seeds):
        err("seeds", f"duplicate seeds in {exp.seeds}")
    for i, s in enumerate(exp.seeds):
        if s < 0:
            err(f"seeds[{i}]", f"seeds must be >= 0, got {s}")
    for i, algo in enumerate(exp.algorithms):
        where = f"algorithms[{i}]"
        if algo.env_runners is not None:
            _build(EnvRunnersSpec, algo.env_runners, f"{where}.env_runners", err)
        if algo.resources is not None:
            for key, value in algo.resources.items():
                if key not in PER_TRIAL_RESOURCES:
                    err(f"{where}.resources.{key}",
                        f"unknown field; allowed here: {', '.join(PER_TRIAL_RESOURCES)}")
                if isinstance(value, bool) or not isinstance(value, (int, float)) or value < 0:
                    err(f"{where}.resources.{key}", f"expected a number >= 0, got {value!r}")
        if algo.variants is not None:
            if algo.name not in VARIANT_ALGORITHMS:
                err(f"{where}.variants", f"only {list(VARIANT_ALGORITHMS)} have variants; remove it "
                                         f"for {algo.name!r}")
            if not algo.variants:
                err(f"{where}.variants", "empty grid: list variants (A, B, C, D) or remove the field")
            for j, v in enumerate(algo.variants):
                if v not in DDPG_VARIANTS:
                    err(f"{where}.variants[{j}]", f"unknown variant {v!r}; choose from {sorted(DDPG_VARIANTS)}")
            clash = sorted(set(algo.settings) & {"adaptive_exploration", "her"})
            if clash:
                err(f"{where}.settings.{clash[0]}", "set by the variants; remove it or drop `variants`")
            if algo.reward is not None:
                err(f"{where}.reward", "set by the variants (A, C standard; B, D reshaped); remove it")
    labels = [m.label for m in exp.methods()]
    dup = sorted({lb for lb in labels if labels.count(lb) > 1})
    if dup:
        err("algorithms", f"two methods are both called {dup[0]!r}; give one a `label`")
    b = exp.budget
    if (b.episodes is None) == (b.env_steps is None):
        err("budget", "give exactly one of episodes, env_steps (e.g. budget: {episodes: 5000})")
    for name in ("episodes", "env_steps"):
        v = getattr(b, name)
        if v is not None and v < 1:
            err(f"budget.{name}", f"must be >= 1, got {v}")
    for m in exp.methods():
        r = m.env_runners
        pre = f"{m.where}.env_runners" if exp.algorithms[int(m.where[11:-1])].env_runners else "env_runners"
        if r.num_env_runners < 0:
            err(f"{pre}.num_env_runners", f"must be >= 0, got {r.num_env_runners}")
        if r.num_envs_per_env_runner < 1:
            err(f"{pre}.num_envs_per_env_runner", f"must be >= 1, got {r.num_envs_per_env_runner}")
        if r.num_cpus_per_env_runner < 0:
            err(f"{pre}.num_cpus_per_env_runner", f"must be >= 0, got {r.num_cpus_per_env_runner}")
        if r.max_num_env_runner_restarts < 0:
            err(f"{pre}.max_num_env_runner_restarts", f"must be >= 0, got {r.max_num_env_runner_restarts}")
        pre = f"{m.where}.resources" if exp.algorithms[int(m.where[11:-1])].resources else "resources"
        if m.resources["num_learners"] < 0:
            err(f"{pre}.num_learners", f"must be >= 0, got {m.resources['num_learners']}")
        for key in ("num_cpus_per_learner", "num_gpus_per_learner"):
            if m.resources[key] < 0:
                err(f"{pre}.{key}", f"must be >= 0, got {m.resources[key]}")
    if b.iteration_env_steps is not None and b.iteration_env_steps < 1:
        err("budget.iteration_env_steps", f"must be >= 1 or null, got {b.iteration_env_steps}")
    res = exp.resources
    if res.num_cpus_for_main_process < 0:
        err("resources.num_cpus_for_main_process", f"must be >= 0, got {res.num_cpus_for_main_process}")
    if res.max_concurrent_trials is not None and res.max_concurrent_trials < 1:
        err("resources.max_concurrent_trials", f"must be >= 1 or null, got {res.max_concurrent_trials}")
    if res.local_num_cpus is not None and res.local_num_cpus < 1:
        err("resources.local_num_cpus", f"must be >= 1 or null, got {res.local_num_cpus}")
    if exp.checkpoint.every_iterations < 0:
        err("checkpoint.every_iterations", f"must be >= 0, got {exp.checkpoint.every_iterations}")
    if exp.checkpoint.select not in ("return", "test"):
        err("checkpoint.select", f"expected 'return' or 'test', got {exp.checkpoint.select!r}")
    if exp.checkpoint.select == "test":
        if exp.checkpoint.test_episodes < 1:
            err("checkpoint.test_episodes", f"must be >= 1 with select: test, got "
                                            f"{exp.checkpoint.test_episodes}")
        if exp.checkpoint.every_iterations < 1:
            err("checkpoint.select", "'test' runs at the periodic checkpoints: set "
                                     "checkpoint.every_iterations >= 1")
    if exp.evaluation.episodes < 0:
        err("evaluation.episodes", f"must be >= 0, got {exp.evaluation.episodes}")
    if exp.evaluation.wind_levels is not None:
        levels = exp.evaluation.wind_levels
        if not isinstance(levels, list) or not levels:
            err("evaluation.wind_levels", f"expected a non-empty list of Beaufort levels, e.g. "
                                          f"[3, 4, 5, 6], got {levels!r}")
        for i, level in enumerate(levels):
            try:
                check_wind_level(level, "the level")
            except ValueError as e:
                err(f"evaluation.wind_levels[{i}]", str(e))
        if len(set(map(str, levels))) != len(levels):
            err("evaluation.wind_levels", f"duplicate levels in {levels}")


def check_component_settings(exp: Experiment, err=None) -> None:
    """Validate env settings and every method's algorithm settings by building their configs."""
    if err is None:
        def err(where, message):
            raise ExperimentError(f"{exp.path}: {where}: {message}")
    from gustwind.config import make_config as make_env_config

    for key in ("wind_level", "reward"):
        if key in exp.env.settings:
            err(f"env.settings.{key}", f"set it with env.{'wind_levels' if key == 'wind_level' else key}")
    try:
        make_env_config(wind_level=exp.env.wind_levels[0], reward=exp.env.reward, **exp.env.settings)
    except (ValueError, TypeError) as e:
        err("env.settings", str(e))
    from algos.registry import build_algorithm_config

    seen = set()
    for m in exp.methods():
        key = (m.algorithm, repr(sorted(m.settings.items())), m.env_runners.num_env_runners)
        if key in seen:
            continue
        seen.add(key)
        try:
            # validate(): the same checks train runs, before anything starts (with the
            # method's env-runner count, which async_sampling needs).
            build_algorithm_config(m.algorithm, m.settings).env_runners(
                num_env_runners=m.env_runners.num_env_runners).validate()
        except (ValueError, TypeError) as e:
            for msg in str(e).splitlines():
                if msg.startswith("algorithm.settings: "):
                    msg = msg[len("algorithm.settings: "):]
                err(f"{m.where}.settings", msg)

