"""The experiment file's fields and a trial's resolved settings, as frozen dataclasses.

One home per setting: every field of an experiment file is a dataclass field below, with its
type, default and a one-line doc (docs/experiments.md is the reference built from them).
:class:`Experiment` is a whole file; its grid expands into :class:`Trial` cells, whose
:class:`TrialSpec` is what a trial runs with, typed all the way from the schema to the
trainable and serialised only where Tune, MLflow and checkpoints need plain data.
"""
from __future__ import annotations

import dataclasses
import typing
from dataclasses import dataclass, field
from typing import Any, Literal, Mapping, Optional

from algos.registry import ALGORITHM_MODULES
from gustwind.config import (  # pure, no PyBullet
    DEFAULT_WIND_LEVEL, RANDOMISED_WIND_FIELDS, REWARD_NAMES, EnvConfig, stored_env_settings)

#: The algorithms an experiment may name (algos.registry's).
ALGORITHM_NAMES = tuple(ALGORITHM_MODULES)
#: The env's rewards (gustwind.config's).
RewardName = Literal[REWARD_NAMES]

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
@dataclass(frozen=True)
class ForceAdaptiveSpec:
    """env.wind_force_adaptive: each named level's training force grown as the policy
    survives it (gustrun.adaptive_force): automatic domain randomisation of the force."""

    levels: list[int] = field(default_factory=list)
    """The levels whose training force adapts, e.g. [5, 6] (levels the episodes draw; the
    others blow their full force)."""
    start: float = 0.5
    """A level's force scale at the start, and the lowest it goes back to (0.5: half its force)."""
    step: float = 0.05
    """How far one judgement moves a level's scale."""
    raise_at: float = 0.3
    """Raise a level's scale by ``step`` (to at most 1, its force) when at least this share of
    its last ``episodes`` training episodes passed (``judge``)."""
    lower_at: float = 0.1
    """Lower it by ``step`` (to no less than ``start``) when fewer than this share passed."""
    episodes: int = 20
    """Training episodes at a level per judgement; the count starts again after each (judge
    tests: unused, a judgement at every checkpoint test)."""
    judge: Literal["walked", "survived", "tests"] = "walked"
    """What moves a level's scale: its training episodes that walked (the tests' walking
    verdict on them, exploration and all) or survived (did not fall; standing still in the
    wind passes), judged every ``episodes`` of them; or ``tests``: at every checkpoint test,
    the deterministic policy's episodes at the level's current training force (the test's
    episodes and directions) that walked."""


@dataclass(frozen=True)
class EnvSpec:
    """The environment: which wind levels (a grid axis), which reward, env settings."""

    wind_levels: list[int] = field(default_factory=lambda: [DEFAULT_WIND_LEVEL])
    """Beaufort wind levels to train at, 0..12 (paper: 3, 4, 5, 6); one trial per level."""
    reward: RewardName = "reshaped"
    """The env's reward (paper 2.5); a DDPG variant or an algorithm's `reward` overrides it."""
    settings: dict[str, Any] = field(default_factory=dict)
    """Overrides of gustwind.config fields by name (e.g. max_torque_nm: 0.45), SI units."""
    wind_curriculum: Optional[list] = None
    """Training wind that grows: [[env_steps, level], ...], e.g. [[0, 3], [50000, 4],
    [100000, 6]]; from a trial's env step N on, its new training episodes blow at the level
    of the last stage at or before N. Starts at 0 with env.wind_levels' one level. The best
    checkpoint (the one tested after training) is ranked within the last stage reached.
    A stage's level may be a list of levels, e.g. [[0, [0, 1, 2, 3]], [60000, [0, 1, 2, 3, 4,
    5, 6]]]: from then each new episode draws its level from the list, as
    env.settings.episode_wind_levels does (which the curriculum then replaces; every stage
    is a list, and env.wind_levels names the trial)."""
    wind_adaptive: bool = False
    """Where each training episode draws its level from a list (env.settings.
    episode_wind_levels or a wind_curriculum of level lists): weight the list's levels after
    every iteration by the trial's own training episodes, a level drawn more often the more
    of its last 50 episodes fell (weight 0.1 + that share; 1.1 before it has 10), so the
    levels the policy has mastered keep a small share and the ones it falls in get the
    training (gustrun.adaptive_wind); logged as train/wind_share/level<L> (the draws) and
    train/wind_falls/level<L> (the recent falls). Needs
    checkpoint.select: test (returns at a changing wind do not rank checkpoints)."""
    wind_adaptive_share: Literal["episodes", "env_steps"] = "episodes"
    """What env.wind_adaptive's weights share out: the training episodes (``episodes``), or
    their env steps (``env_steps``: each level's weight divided by the mean length of its
    recent episodes, so a level that falls within a second is drawn about ten times as often
    as one of the same weight that lasts the 10 s, and gets the experience its weight says)."""
    wind_adaptive_score: Literal["falls", "not_walking", "tests"] = "falls"
    """What env.wind_adaptive counts against a level: its training episodes that fell
    (``falls``), or those that are not stable walking (``not_walking``: fell, or stood, or
    left the path; gustrun.evaluate.WALKING applied to the training episode), so a level the
    policy only survives in keeps its draws; logged as train/wind_not_walking/level<L>; or,
    ``tests``, those of the last checkpoint test at that level that did not walk (the
    deterministic policy, where the training episodes explore; a level the tests do not
    cover keeps its fall share)."""
    wind_adaptive_floor: float = 0.1
    """env.wind_adaptive's weight of a level beyond its score: a level's weight is this plus
    the share of its recent episodes (or test episodes) that count against it, so a mastered
    level is drawn ``floor / (1 + floor)`` as often as one that is never walked (0.1: a
    tenth; 1: half). Raise it to keep the levels already walked in the mix."""
    settings_curriculum: Optional[list] = None
    """Training wind settings that change with a trial's env steps: [[env_steps, {setting:
    value, ...}], ...], e.g. [[0, {wind_force_scale: 0.6, gust_sigma: 0.0}], [100000,
    {wind_force_scale: 0.8}], [200000, {}]]; from env step N on, new training episodes blow
    with the last stage at or before N, each setting a stage does not name at the file's
    value (env.settings, else the default). Only the wind's settings (gustwind.config.
    CURRICULUM_SETTINGS: the force scale, gusts, direction); the levels are
    wind_curriculum's. The checkpoint tests and the evaluation blow the file's wind."""
    wind_force_adaptive: Optional[ForceAdaptiveSpec] = None
    """Grow each named level's training force as the policy survives it, e.g. {levels: [5,
    6], start: 0.5}: a level starts at ``start`` times its force and, after every
    ``episodes`` training episodes there, moves up by ``step`` (to at most its force) when
    ``raise_at`` of them walked (``judge``), down (to no less than ``start``) when fewer than
    ``lower_at`` did (gustrun.adaptive_force). The checkpoint tests and the evaluation blow
    the full force."""


@dataclass(frozen=True)
class AlgorithmSpec:
    """One entry of the method axis: an algorithm, optionally its variants, its settings."""

    name: Literal[ALGORITHM_NAMES] = "ddpg"
    """Algorithm (algos.registry: a new algorithm is one line there)."""
    variants: Optional[list[str]] = None
    """DDPG only: paper variants A-D (each one method of the grid); null = settings as given."""
    label: Optional[str] = None
    """Method name in runs and the report (default: name, or name-variant, e.g. ddpg-D)."""
    reward: Optional[RewardName] = None
    """Env reward for this algorithm (default: env.reward; a variant sets its own)."""
    settings: dict[str, Any] = field(default_factory=dict)
    """The algorithm's make_config settings (algos/<name>/ documents them)."""
    env_runners: Optional[dict[str, Any]] = None
    """Overrides of the top-level env_runners group for this algorithm (e.g. A3C needs >= 1)."""
    resources: Optional[dict[str, Any]] = None
    """Overrides of the per-trial resources fields (num_cpus_for_main_process and the
    learner fields) for this algorithm."""
    init: Optional[str] = None
    """Start from a trained trial instead of fresh nets (fine-tuning, or going on where a
    run's machine and replay buffer are gone): a checkpoint folder (``checkpoint_NNNNNN``,
    or its ``test_chosen/``) or a trial folder (its best checkpoint, as ``gustwind evaluate``
    picks), of the same algorithm with the same nets and observations (checked before Ray
    starts). The nets start as the checkpoint's: policy, critics, their targets, the
    averaged policy, batch-norm statistics. Everything else starts fresh (optimisers and
    replay buffer too, unless ``init_with`` carries them): counters, budget, the wind schedule. The warm-up steps act with that
    policy and its exploration, not at random (``random_warmup`` is off unless set). On a
    cluster, give a path every node reads (the shared storage)."""
    init_policy: Literal["averaged", "online"] = "averaged"
    """With ``init`` from a run whose deterministic policy is an average of its policy's
    weights (``policy_average_tau``): ``averaged`` starts the policy that explores and
    learns as that average (the policy the run tested and kept; its online policy may not
    walk at all), ``online`` as the run's online policy (a run going on as it was)."""
    init_with: list[Literal["optimizer", "replay_buffer"]] = field(default_factory=list)
    """With ``init`` from a periodic checkpoint (``checkpoint_NNNNNN``, or a trial folder
    whose best is one), what the start carries besides the nets: ``optimizer``, the
    optimisers' state (Adam's moments and step counts; the learning rates stay this
    entry's); ``replay_buffer``, the transitions the run had (the newest that fit this
    entry's capacity), learned from before the new ones. Both: the run going on in the new
    settings as it would have gone on in its own. A policy file or a ``test_chosen/``
    folder carries the nets only."""


@dataclass(frozen=True)
class BudgetSpec:
    """How long each trial trains: give exactly one of episodes and env_steps."""

    episodes: Optional[int] = None
    """Stop after this many completed training episodes (paper: 5000)."""
    env_steps: Optional[int] = None
    """Stop after this many sampled env steps (0.025 s each)."""
    iteration_env_steps: Optional[int] = None
    """Env steps per training iteration (RLlib min_sample_timesteps_per_iteration): how often
    results are tracked, checkpoints taken and the budget checked; null = the algorithm's."""


@dataclass(frozen=True)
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


@dataclass(frozen=True)
class TrialResourcesSpec:
    """Ray resources of each trial (an algorithm entry may override them)."""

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


#: The per-trial resources fields (those an algorithm entry may override).
PER_TRIAL_RESOURCES = tuple(f.name for f in dataclasses.fields(TrialResourcesSpec))


@dataclass(frozen=True)
class ResourcesSpec(TrialResourcesSpec):
    """Ray resources per trial (above) and for the whole experiment."""

    max_concurrent_trials: Optional[int] = None
    """Most trials running at once; null = as many as the cluster fits."""
    local_num_cpus: Optional[int] = None
    """CPUs of the fresh local Ray started by --local (null = all of this machine's)."""


@dataclass(frozen=True)
class CheckpointSpec:
    """Trial checkpoints (Tune): periodic ones for --resume, the best one for testing."""

    every_iterations: int = 10
    """Checkpoint every this many training iterations (what --resume restarts from); 0 = off."""
    best: bool = True
    """Also checkpoint whenever the 100-episode mean return reaches a new best (paper 3.2:
    the best attempt is the one tested); the best and the latest are kept."""
    select: str = "test"
    """What "best" means: "test" (the default), a short seeded deterministic test at every
    periodic checkpoint (test_episodes episodes at each of the trial's test wind levels,
    seeds 20000 on, apart from the evaluation's), ranked by the share of episodes that walk
    (gustwind.rollout.walks) and then by their mean return, logged as checkpoint_test/*
    (TD7's choice: the kept policy is one that walks); "return", the paper's rule (3.2), the
    100-episode mean training return, with exploration noise and falls (the paper grids
    keep it)."""
    test_episodes: int = 5
    """Deterministic episodes per wind level at every periodic checkpoint (at most 400 env
    steps each, without gradient updates), whatever select is; 0: no checkpoint tests (then
    select must be "return")."""
    test_wind_levels: Optional[list[int]] = None
    """The wind levels of those tests (default: the trial's level, a curriculum's last, or
    every level of env.settings.episode_wind_levels when each episode draws its wind)."""
    test_wind_directions: Optional[list[str]] = None
    """Also turn the tests' wind: each level's test runs its test_episodes in each of these
    directions (gustrun.robustness's names: to_left, to_right, head, tail, wandering), so a
    level counts test_episodes x directions episodes, and each cell is logged too
    (checkpoint_test/level<L>/<direction>/walking_rate, survival_rate,
    distance_m_mean, episodes); walking_rate_min is then the least cell's. null = the trial's own test wind (the env's direction)."""
    test_every_iterations: Optional[int] = None
    """Also test the policy every this many iterations between the periodic checkpoints
    (the periodic ones are always tested); a test there that scores best so far (under
    select: test) is saved as a checkpoint too, the others save nothing. null = only the
    periodic checkpoints are tested. 1 finds a first walk to the iteration without writing
    a checkpoint and replay buffer at every test."""
    test_workers: int = 1
    """Processes a checkpoint test plays its episodes in, that many at a time: the trial's
    own and test_workers - 1 episode workers beside it, asking no CPUs (they use the
    trial's cores while the learner waits for the test, e.g. an async env runner's); every
    process runs the same TorchScript net and episodes count in seed order, so the test
    decides what one process decides (gustrun.test_workers)."""
    test_stop_below: Optional[float] = None
    """Stop a level's test as soon as its walking share can no longer reach this share (0.8
    of 10 episodes: at the third that does not walk); the test's checkpoint_test/* then count
    the episodes it ran (checkpoint_test/episodes). A checkpoint that reaches the share runs
    every episode, so which checkpoints walk at it is decided exactly as without the stop;
    the tests of those that do not cost less. null = every episode runs."""
    test_online_policy: bool = False
    """Where the deterministic policy is an average of the policy's weights
    (``policy_average_tau`` > 0): test the online policy too, at the same checkpoints on the
    same episodes, logged as checkpoint_test_online/* (what is kept is still chosen by the
    averaged policy's test). One trial then measures the walk with and without the average:
    the average changes no training step. Doubles the tests' cost."""
    max_failures: int = 2
    """Times a failed trial (its process or its node lost, e.g. a spot node taken back) is
    restarted from its latest checkpoint before it counts as failed (Tune's
    FailureConfig.max_failures); 0 = never."""


@dataclass(frozen=True)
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


@dataclass(frozen=True)
class TrackingSpec:
    """What goes to MLflow (the URI itself comes from --tracking-uri / MLFLOW_TRACKING_URI)."""

    experiment_name: Optional[str] = None
    """MLflow experiment name (default: the experiment's `name`)."""
    log_per_episode: bool = True
    """Log each episode's return, length and distance at step = episode (raw curves)."""


#: Experiment fields that load_experiment sets, not the file: a file may not give them, and
#: the resolved experiment.yaml leaves them out.
LOADER_FIELDS = frozenset({"path", "algorithm_positions"})


def file_fields(cls) -> list[str]:
    """The fields of a spec dataclass that an experiment file may give."""
    return [f.name for f in dataclasses.fields(cls) if f.name not in LOADER_FIELDS]


def as_file_data(exp: "Experiment") -> dict:
    """The experiment as file data (defaults filled in), without the loader's fields."""
    return {k: v for k, v in dataclasses.asdict(exp).items() if k not in LOADER_FIELDS}


@dataclass(frozen=True)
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
    algorithm_positions: tuple[int, ...] = ()
    """Where --only kept part of the algorithms: each kept entry's index in the file, so that
    an error names the entry the user wrote (set by load_experiment; empty: all, as listed)."""

    @property
    def experiment_name(self) -> str:
        return self.tracking.experiment_name or self.name

    def methods(self) -> list["Method"]:
        """The method axis: each algorithm entry, once per DDPG variant it lists."""
        out = []
        for i, algo in enumerate(self.algorithms):
            in_file = self.algorithm_positions[i] if self.algorithm_positions else i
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
                resources = TrialResourcesSpec(**{
                    key: (algo.resources or {}).get(key, getattr(self.resources, key))
                    for key in PER_TRIAL_RESOURCES})
                out.append(Method(label, algo.name, variant, reward, settings, runners,
                                  resources, f"algorithms[{in_file}]", i, algo.init,
                                  algo.init_policy, tuple(algo.init_with)))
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
    resources: TrialResourcesSpec  # with this algorithm's overrides
    where: str  # the YAML field it came from, for errors (its index in the file)
    index: int  # its algorithm entry's position in Experiment.algorithms
    init: Optional[str] = None  # AlgorithmSpec.init (an absolute checkpoint path once loaded)
    init_policy: str = "averaged"  # AlgorithmSpec.init_policy
    init_with: tuple = ()  # AlgorithmSpec.init_with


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

    def spec(self) -> "TrialSpec":
        """The trial's full resolved settings, typed (a dict only at the Tune and MLflow
        boundary: TrialSpec.to_dict)."""
        e = self.experiment
        stages = e.env.wind_curriculum
        settings = {"profile": EnvConfig.profile, **e.env.settings}
        if draws_levels(stages):
            # A curriculum of level sets: its first stage is what the env draws from at the
            # start (the trial then sets each later stage's list on its env runners).
            settings["episode_wind_levels"] = list(stages[0][1])
        return TrialSpec(
            experiment=e.name, trial=self.name, method=self.method.label,
            algorithm=self.method.algorithm, variant=self.method.variant or "",
            wind_level=self.wind_level, seed=self.seed,
            # The profile is always recorded, so the run still means the same robot if the
            # default changes (gustwind.config.stored_env_settings).
            env=TrialEnvSpec(reward=self.method.reward,
                             settings=settings,
                             wind_curriculum=[list(s) for s in stages] if stages else None,
                             wind_adaptive=bool(e.env.wind_adaptive),
                             wind_adaptive_score=e.env.wind_adaptive_score,
                             wind_adaptive_share=e.env.wind_adaptive_share,
                             wind_adaptive_floor=float(e.env.wind_adaptive_floor),
                             settings_curriculum=([[int(n), dict(v)] for n, v in
                                                   e.env.settings_curriculum]
                                                  if e.env.settings_curriculum else None),
                             wind_force_adaptive=e.env.wind_force_adaptive),
            algorithm_settings=dict(self.method.settings),
            budget=e.budget, env_runners=self.method.env_runners,
            resources=self.method.resources, checkpoint=e.checkpoint,
            evaluation=e.evaluation, tracking=e.tracking, init_from=self.method.init,
            init_policy=self.method.init_policy if self.method.init else None,
            init_with=list(self.method.init_with) if self.method.init else [])


# ------------------------------------------------------------------- trial spec --
#: File in every checkpoint with the trial's counters and its spec (TrialSpec.to_dict()),
#: read by `gustwind evaluate` and `gustwind export`.
STATE_FILE = "gustrun_trial.json"
#: Under checkpoint.select: return, the subfolder of a trial checkpoint that holds the best
#: checkpoint by test so far (its policy and a STATE_FILE): itself a checkpoint that
#: `gustwind evaluate` and `gustwind export` read, evaluated after training beside the kept one.
TEST_CHOSEN_SUBDIR = "test_chosen"


@dataclass(frozen=True)
class TrialEnvSpec:
    """A trial's env: its reward, its env settings (the profile always named), its wind."""

    reward: RewardName = EnvSpec.reward
    settings: dict = field(default_factory=dict)
    """gustwind.config fields by name, ``profile`` among them."""
    wind_curriculum: Optional[list] = None
    """[[env_steps, level or [levels]], ...] (EnvSpec.wind_curriculum), or None."""
    wind_adaptive: bool = False
    """EnvSpec.wind_adaptive: the drawn levels weighted by the trial's recent falls."""
    wind_adaptive_score: str = "falls"
    """EnvSpec.wind_adaptive_score: "falls", "not_walking" or "tests"."""
    wind_adaptive_share: str = "episodes"
    """EnvSpec.wind_adaptive_share: "episodes" or "env_steps"."""
    wind_adaptive_floor: float = 0.1
    """EnvSpec.wind_adaptive_floor: a level's weight beyond its score."""
    settings_curriculum: Optional[list] = None
    """[[env_steps, {wind setting: value}], ...] (EnvSpec.settings_curriculum), or None."""
    wind_force_adaptive: Optional[ForceAdaptiveSpec] = None
    """EnvSpec.wind_force_adaptive's rule, or None."""

    @classmethod
    def of_stored(cls, record: Mapping) -> "TrialEnvSpec":
        """The env of a stored run: a trial spec's (TrialSpec.to_dict) or an exported
        policy's metadata, both ``{"env": {...}}``. One stored before the profile was
        recorded was made on gustwind.config.LEGACY_PROFILE (stored_env_settings)."""
        env = _from_stored(cls, record.get("env") or {})
        return dataclasses.replace(env, settings=stored_env_settings(record))

    def env_kwargs(self, reward: Optional[str] = None) -> dict:
        """GustyBipedEnv keyword arguments of this env (or with ``reward``), without the
        wind level."""
        return {**self.settings, "reward": reward or self.reward}

    def test_env_kwargs(self, reward: Optional[str] = None) -> dict:
        """env_kwargs for a test (checkpoint tests, evaluation, the robustness map): the wind
        it is asked for, so without the settings that draw each training episode's wind."""
        return {k: v for k, v in self.env_kwargs(reward).items()
                if k not in RANDOMISED_WIND_FIELDS}


@dataclass(frozen=True)
class TrialSpec:
    """One trial's resolved settings, from the schema to the trainable (frozen); a dict only
    where Tune (param_space), MLflow (params) and the checkpoint state file need one."""

    experiment: str
    """The experiment's name."""
    trial: str
    """The trial's name, e.g. ``ddpg-D_wind3_seed0``."""
    method: str
    """The method's label, e.g. ``ddpg-D``."""
    algorithm: str
    """algos.registry name."""
    variant: str
    """DDPG variant A-D, or "" for none."""
    wind_level: int
    """Training wind (a curriculum's first level)."""
    seed: int
    env: TrialEnvSpec
    algorithm_settings: dict
    """The algorithm's settings (its make_config's, typed and checked by its Settings class)."""
    budget: BudgetSpec
    env_runners: EnvRunnersSpec
    resources: TrialResourcesSpec
    checkpoint: CheckpointSpec
    evaluation: EvaluationSpec
    tracking: TrackingSpec
    init_from: Optional[str] = None
    """AlgorithmSpec.init: the checkpoint whose nets the trial starts from (absolute), or None."""
    init_policy: Optional[str] = None
    """AlgorithmSpec.init_policy with init_from, else None."""
    init_with: list[str] = field(default_factory=list)
    """AlgorithmSpec.init_with with init_from, else empty."""

    @property
    def run_name(self) -> str:
        """MLflow run name a person can read: ``ddpg-D / wind 3 / seed 0``."""
        return f"{self.method} / wind {self.wind_level} / seed {self.seed}"

    @property
    def test_level(self) -> int:
        """The wind a trained policy is tested at: the trial's, or its curriculum's last."""
        stages = self.env.wind_curriculum
        if stages and not draws_levels(stages):
            return int(stages[-1][1])
        return int(self.wind_level)

    @property
    def checkpoint_test_levels(self) -> list[int]:
        """The wind levels of the checkpoint tests (CheckpointSpec.test_wind_levels): by
        default every level the training episodes draw from (a curriculum's last stage
        when its stages are level lists), else the test level."""
        if self.checkpoint.test_wind_levels:
            return [int(level) for level in self.checkpoint.test_wind_levels]
        stages = self.env.wind_curriculum
        drawn = (stages[-1][1] if draws_levels(stages)
                 else self.env.settings.get("episode_wind_levels"))
        return sorted({int(level) for level in drawn}) if drawn else [self.test_level]

    def to_dict(self) -> dict:
        """Plain data (JSON), for Tune, MLflow and the checkpoint state file."""
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, data: Mapping) -> "TrialSpec":
        """The spec from :meth:`to_dict`'s data, also as an older gustwind stored it (Tune's
        experiment state of a grid being resumed, a checkpoint's state file): fields it
        lacks take their defaults here, keys it no longer has are ignored."""
        checkpoint = dict(data.get("checkpoint") or {})
        if "select" not in checkpoint:
            # Stored before checkpoint.select existed: ranked by return, no checkpoint tests.
            checkpoint.update(select="return", test_episodes=0)
        spec = _from_stored(cls, {**data, "checkpoint": checkpoint})
        return dataclasses.replace(spec, env=TrialEnvSpec.of_stored(data))


def _from_stored(cls, data: Mapping):
    """An instance of dataclass ``cls`` from stored plain data: nested dataclasses built,
    fields the data lacks take their defaults, unknown keys ignored (no checks: the data
    was checked when it was written)."""
    hints = typing.get_type_hints(cls)
    kwargs = {}
    for f in dataclasses.fields(cls):
        if f.name in data:
            value, tp = data[f.name], hints[f.name]
            if typing.get_origin(tp) is typing.Union:  # Optional[X]: X, where value is given
                tp = next(a for a in typing.get_args(tp) if a is not type(None))
            if dataclasses.is_dataclass(tp) and isinstance(value, Mapping):
                value = _from_stored(tp, value)
            kwargs[f.name] = value
    return cls(**kwargs)


def budget_of(data: Mapping) -> BudgetSpec:
    """A budget stored as plain data (the one the driver publishes for a run)."""
    return _from_stored(BudgetSpec, data)


def draws_levels(stages) -> bool:
    """Whether a wind curriculum's stages are level lists (each episode draws from the
    stage's list; the checks make every stage the same kind)."""
    return bool(stages) and isinstance(stages[0][1], (list, tuple))


def curriculum_settings(stages, env_steps: int, base: Mapping) -> Optional[dict]:
    """The settings curriculum's wind settings at ``env_steps`` (env.settings_curriculum):
    every setting some stage names, at the last stage's value at or before ``env_steps``,
    else ``base``'s (the file's env.settings), else the default; None without one."""
    if not stages:
        return None
    from gustwind.config import WindConfig

    names = sorted({name for _, stage in stages for name in stage})
    now = dict(stages[0][1])
    for steps, stage in stages:
        if env_steps >= steps:
            now = dict(stage)
    default = WindConfig()
    return {name: now[name] if name in now else base.get(name, getattr(default, name))
            for name in names}


def curriculum_level(stages, env_steps: int):
    """The curriculum's level at ``env_steps``: an int, or the list of levels episodes draw
    from when its stages are lists (None without a curriculum)."""
    if not stages:
        return None
    level = stages[0][1]
    for steps, stage_level in stages:
        if env_steps >= steps:
            level = stage_level
    return [int(v) for v in level] if isinstance(level, (list, tuple)) else int(level)

