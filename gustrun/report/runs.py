"""Loading the tracked runs of a grid from MLflow, and the numbers computed from them (running
means, the threshold episode, grouping by method and level)."""
from __future__ import annotations

from collections import defaultdict
from dataclasses import dataclass, field
from typing import Optional

import numpy as np

from gustrun import metric_names as N
from gustwind.wind import WIND_DIRECTIONS as DIRECTIONS

#: Reward that "indicates the robot's ability to achieve stable walking" (paper 3.4).
DEFAULT_THRESHOLD = 135.0


#: Episodes in the running mean (paper Figures 6-11: "the most recent 100 episodes").
DEFAULT_WINDOW = 100


#: Wind level of Table 3.
TABLE3_WIND_LEVEL = 3


#: Paper Table 3: episodes to first reach reward 135 at wind level 3 (A3C never did).
PAPER_TABLE3 = {"sac": 2890, "ddpg-A": 2578, "ddpg-B": 2496, "ddpg-C": 2004, "ddpg-D": 2269}


#: Method descriptions in the paper's words (section 3.2), for tables and titles.
METHOD_TITLES = {
    "ddpg-A": "standard DDPG (A)", "ddpg-B": "DDPG + reward reshaping (B)",
    "ddpg-C": "DDPG + adaptive exploration + HER (C)", "ddpg-D": "proposed method (D)",
    "sac": "SAC", "a3c": "A3C",
}


_ORDER = ["ddpg-A", "ddpg-B", "ddpg-C", "ddpg-D", "sac", "a3c"]


class ReportError(ValueError):
    """Nothing to report on; the message says what was looked for."""


@dataclass
class RunData:
    run_id: str
    method: str
    wind_level: int
    seed: int
    returns: np.ndarray  # per-episode, index i = episode i + 1
    eval_distance_m: Optional[float] = None
    eval_survival: Optional[float] = None
    #: tested level -> {"distance_m_mean": .., "survival_rate": .., ...} (``eval/level<L>/``)
    eval_by_level: dict = field(default_factory=dict)
    #: per training iteration: episodes so far, env steps so far, training seconds so far
    iter_episodes: np.ndarray = field(default_factory=lambda: np.zeros(0))
    iter_env_steps: np.ndarray = field(default_factory=lambda: np.zeros(0))
    iter_seconds: np.ndarray = field(default_factory=lambda: np.zeros(0))
    #: the periodic checkpoints' tests (checkpoint.select: test): the episodes trained when
    #: each was taken, and the share of its test episodes that walked
    test_at_episodes: np.ndarray = field(default_factory=lambda: np.zeros(0))
    test_walking_rate: np.ndarray = field(default_factory=lambda: np.zeros(0))
    #: under checkpoint.select: return, the best checkpoint by test, tested as the kept one
    #: (``eval_test_chosen/``): by level as eval_by_level, and the env steps it was taken at
    test_chosen_by_level: dict = field(default_factory=dict)
    test_chosen_env_steps: Optional[float] = None
    #: the env reward the trial trained on (its ``reward`` tag; "" where it has none)
    reward: str = ""
    #: where the checkpoint tests ran at several levels (``checkpoint_test/level<L>/``):
    #: level -> {"walking_rate", "survival_rate", "episodes"} arrays, one value a test, in
    #: the order of ``test_at_episodes``
    test_by_level: dict = field(default_factory=dict)
    #: checkpoint.test_wind_directions: level -> direction -> the same arrays, per cell
    test_by_cell: dict = field(default_factory=dict)
    #: checkpoint.test_online_policy: the online policy's walking rate at the same tests,
    #: where the tested policy is an average of its weights (empty where not tested)
    test_online_walking_rate: np.ndarray = field(default_factory=lambda: np.zeros(0))
    #: where the training episodes drew their wind level: one row per episode, (episode
    #: number, its level, its length in env steps) (``episode/wind_level``,
    #: ``episode/length``; no rows where not logged)
    wind_episodes: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    #: env.wind_adaptive: level -> per-iteration share of the draws and recent fall share
    #: (``train/wind_share/level<L>``, ``train/wind_falls/level<L>``), aligned with
    #: ``iter_episodes`` (NaN where an iteration did not log the level)
    wind_share: dict = field(default_factory=dict)
    wind_falls: dict = field(default_factory=dict)
    #: what wind_falls counts: "falls", or "not walking" (env.wind_adaptive_score:
    #: not_walking, ``train/wind_not_walking/level<L>``)
    wind_score: str = "falls"
    #: env.wind_force_adaptive: level -> per-iteration training force scale
    #: (``train/wind_force_scale/level<L>``), aligned with ``iter_episodes``
    wind_force: dict = field(default_factory=dict)
    #: the trial's recorded settings (its ``spec.*`` MLflow params), for telling apart
    #: trials of one method that ran with other settings (:func:`label_variants`)
    spec: dict = field(default_factory=dict)

    def at_episode(self, episode: int) -> tuple[Optional[float], Optional[float]]:
        """(env steps, training seconds) at the end of the iteration that ran ``episode``."""
        if self.iter_episodes.size == 0:
            return None, None
        i = int(np.searchsorted(self.iter_episodes, episode))
        if i >= self.iter_episodes.size:
            return None, None
        steps = float(self.iter_env_steps[i]) if i < self.iter_env_steps.size else None
        secs = float(self.iter_seconds[i]) if i < self.iter_seconds.size else None
        return steps, secs

    def tested(self, chosen: str = "kept") -> dict:
        """Evaluation metrics by the level they were measured at (see the module doc), of the
        kept checkpoint or (``chosen="test"``) of the best checkpoint by test."""
        if chosen == "test":
            return self.test_chosen_by_level
        if self.eval_by_level:
            return self.eval_by_level
        if self.eval_distance_m is None:
            return {}
        return {self.wind_level: {"distance_m_mean": self.eval_distance_m,
                                  "survival_rate": self.eval_survival}}


def eval_metrics_by_level(metrics: dict, level_prefix: str = N.EVAL_LEVEL_PREFIX) -> dict:
    """{level: {name: value}} from ``eval/level<L>/<name>`` metric keys (or another prefix's)."""
    out: dict = defaultdict(dict)
    for key, value in metrics.items():
        if key.startswith(level_prefix):
            level, _, name = key[len(level_prefix):].partition("/")
            if level.isdigit() and name:
                out[int(level)][name] = value
    return dict(out)


def test_chosen_by_level(metrics: dict, own_level: int) -> dict:
    """The ``eval_test_chosen/`` metrics by level: its level<L>/ keys, else its own level's."""
    prefix = N.EVAL_TEST_CHOSEN_PREFIX
    by_level = eval_metrics_by_level(metrics, prefix + "level")
    if by_level:
        return by_level
    own = {k[len(prefix):]: v for k, v in metrics.items()
           if k.startswith(prefix) and "/" not in k[len(prefix):]
           and not k[len(prefix):].startswith("train_")}
    return {own_level: own} if own else {}


def running_mean(values: np.ndarray, window: int) -> np.ndarray:
    """Mean of the last ``window`` values at each index (fewer at the start)."""
    values = np.asarray(values, dtype=float)
    if values.size == 0:
        return values
    c = np.cumsum(np.insert(values, 0, 0.0))
    idx = np.arange(1, values.size + 1)
    lo = np.maximum(0, idx - window)
    return (c[idx] - c[lo]) / (idx - lo)


def episodes_to_threshold(returns: np.ndarray, threshold: float, window: int) -> Optional[int]:
    """First episode (1-based) whose full ``window``-episode running mean is >= threshold."""
    returns = np.asarray(returns, dtype=float)
    if returns.size < window:
        return None
    mean = running_mean(returns, window)
    hits = np.nonzero(mean[window - 1:] >= threshold)[0]
    return int(hits[0] + window) if hits.size else None


def metric_history(client, run_id: str, key: str) -> np.ndarray:
    hist = sorted(client.get_metric_history(run_id, key), key=lambda m: m.step)
    return np.array([m.value for m in hist], dtype=float)


def _checkpoint_test_history(client, run_id: str, prefix: str = N.CHECKPOINT_TEST_PREFIX
                             ) -> tuple[np.ndarray, np.ndarray]:
    """(episodes, walking rate) of each periodic checkpoint's test, in training order (of the
    online policy's with ``prefix`` checkpoint_test_online/)."""
    hist = sorted(client.get_metric_history(run_id, prefix + "walking_rate"),
                  key=lambda m: m.step)
    return (np.array([m.step for m in hist], dtype=float),
            np.array([m.value for m in hist], dtype=float))


def _checkpoint_test_levels(client, run_id: str, metrics: dict,
                            at_episodes: np.ndarray) -> tuple[dict, dict]:
    """({level: {name: per-test array}}, {level: {direction: {name: per-test array}}}) of
    the checkpoint tests' ``level<L>/`` and ``level<L>/<direction>/`` metrics (the walking
    and survival rates and the episodes run), aligned with ``at_episodes``."""
    prefix = N.CHECKPOINT_TEST_PREFIX + "level"

    def arrays(key_prefix: str) -> dict:
        got = {}
        for name in ("walking_rate", "survival_rate", "episodes"):
            by_step = {m.step: m.value for m in
                       client.get_metric_history(run_id, f"{key_prefix}{name}")}
            got[name] = np.array([by_step.get(int(e), np.nan) for e in at_episodes], dtype=float)
        return got

    levels, cells = {}, {}
    for level, names in sorted(eval_metrics_by_level(metrics, prefix).items()):
        levels[level] = arrays(f"{prefix}{level}/")
        directions = [d for d in DIRECTIONS if f"{d}/episodes" in names]
        if directions:
            cells[level] = {d: arrays(f"{prefix}{level}/{d}/") for d in directions}
    return levels, cells


def _per_level_history(client, run_id: str, metrics: dict, prefix: str,
                       at_episodes: np.ndarray) -> dict:
    """{level: per-iteration array} of the ``<prefix>level<L>`` metrics, aligned with
    ``at_episodes`` (the iterations' steps)."""
    stem, got = prefix + "level", {}
    for key in metrics:
        if key.startswith(stem) and key[len(stem):].isdigit():
            by_step = {m.step: m.value for m in client.get_metric_history(run_id, key)}
            got[int(key[len(stem):])] = np.array(
                [by_step.get(int(e), np.nan) for e in at_episodes], dtype=float)
    return dict(sorted(got.items()))


def _wind_scores(client, run_id: str, metrics: dict, at_episodes: np.ndarray) -> dict:
    """RunData's wind_falls and wind_score: the recent falls per level, or under
    env.wind_adaptive_score not_walking the episodes not walking."""
    for prefix, score in ((N.TRAIN_WIND_FALLS_PREFIX, "falls"),
                          (N.TRAIN_WIND_NOT_WALKING_PREFIX, "not walking")):
        got = _per_level_history(client, run_id, metrics, prefix, at_episodes)
        if got:
            return {"wind_falls": got, "wind_score": score}
    return {}


def _wind_episodes(client, run_id: str) -> np.ndarray:
    """(episode, wind level, length) rows of the episodes that logged their level."""
    lengths = {m.step: m.value for m in client.get_metric_history(run_id, N.EPISODE_LENGTH)}
    rows = sorted((m.step, m.value, lengths.get(m.step, np.nan))
                  for m in client.get_metric_history(run_id, N.EPISODE_WIND_LEVEL))
    return np.array(rows, dtype=float).reshape(-1, 3)


def _iteration_history(client, run_id: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(episodes, env steps, seconds) at each iteration, from the iteration metrics."""
    steps = sorted(client.get_metric_history(run_id, N.TRAIN_ENV_STEPS), key=lambda m: m.step)
    secs = {m.step: m.value for m in client.get_metric_history(run_id, N.TIME_TOTAL_S)}
    episodes = np.array([m.step for m in steps], dtype=float)
    return (episodes, np.array([m.value for m in steps], dtype=float),
            np.array([secs.get(m.step, np.nan) for m in steps], dtype=float))


def load_runs(client, experiment_name: str, *, all_grids: bool = False,
              finished_only: bool = False):
    """(experiment_id, parent run id or None, [RunData]) of the experiment's trial runs
    (``finished_only``: only those whose MLflow status is FINISHED, i.e. trained to their
    budget and tested; a grid still training, or one interrupted, has RUNNING or KILLED runs)."""
    exp = client.get_experiment_by_name(experiment_name)
    if exp is None:
        names = [e.name for e in client.search_experiments(max_results=50)]
        raise ReportError(f"no MLflow experiment {experiment_name!r} in the tracking store; "
                          f"it has {names}")
    runs = client.search_runs([exp.experiment_id], filter_string="tags.role = 'trial'",
                              max_results=5000)
    if not runs:
        raise ReportError(f"experiment {experiment_name!r} has no trial runs; train it first")
    parent = None
    if not all_grids:
        grids = client.search_runs([exp.experiment_id], filter_string="tags.role = 'grid'",
                                   order_by=["attributes.start_time DESC"], max_results=1000)
        with_trials = {r.data.tags.get("mlflow.parentRunId") for r in runs}
        grids = [g for g in grids if g.info.run_id in with_trials]
        if grids:
            parent = grids[0].info.run_id
            runs = [r for r in runs if r.data.tags.get("mlflow.parentRunId") == parent]
    if finished_only:
        runs = [r for r in runs if r.info.status == "FINISHED"]
        if not runs:
            raise ReportError(f"experiment {experiment_name!r} has no finished trial runs yet; "
                              "leave out --finished-only to see the runs in progress")
    data = []
    for r in runs:
        tags = r.data.tags
        test_at, test_rate = _checkpoint_test_history(client, r.info.run_id)
        iterations = _iteration_history(client, r.info.run_id)
        levels_drawn = (N.EPISODE_WIND_LEVEL in r.data.metrics)
        data.append(RunData(
            run_id=r.info.run_id, method=tags.get("method", "?"),
            wind_level=int(tags.get("wind_level", -1)), seed=int(tags.get("seed", -1)),
            reward=tags.get("reward", ""),
            returns=metric_history(client, r.info.run_id, N.EPISODE_RETURN),
            eval_distance_m=r.data.metrics.get(N.EVAL_DISTANCE_M_MEAN),
            eval_survival=r.data.metrics.get(N.EVAL_SURVIVAL_RATE),
            eval_by_level=eval_metrics_by_level(r.data.metrics),
            test_chosen_by_level=test_chosen_by_level(r.data.metrics,
                                                      int(tags.get("wind_level", -1))),
            test_chosen_env_steps=r.data.metrics.get(N.EVAL_TEST_CHOSEN_PREFIX + "train_env_steps"),
            **dict(zip(("iter_episodes", "iter_env_steps", "iter_seconds"), iterations)),
            test_at_episodes=test_at, test_walking_rate=test_rate,
            **dict(zip(("test_by_level", "test_by_cell"), _checkpoint_test_levels(
                client, r.info.run_id, r.data.metrics, test_at))),
            test_online_walking_rate=_checkpoint_test_history(
                client, r.info.run_id, N.CHECKPOINT_TEST_ONLINE_PREFIX)[1],
            wind_episodes=(_wind_episodes(client, r.info.run_id) if levels_drawn
                           else np.zeros((0, 3))),
            wind_share=_per_level_history(client, r.info.run_id, r.data.metrics,
                                          N.TRAIN_WIND_SHARE_PREFIX, iterations[0]),
            **_wind_scores(client, r.info.run_id, r.data.metrics, iterations[0]),
            wind_force=_per_level_history(client, r.info.run_id, r.data.metrics,
                                          N.TRAIN_WIND_FORCE_SCALE_PREFIX, iterations[0]),
            spec={k: v for k, v in r.data.params.items() if k.startswith(SPEC_PREFIX)},
        ))
    return exp.experiment_id, parent, data


#: The MLflow params that record a trial's settings.
SPEC_PREFIX = "spec."
#: Settings that differ between the trials of one grid by design (or say nothing of how it
#: learns): never a variant.
_NOT_VARIANTS = ("spec.seed", "spec.trial", "spec.wind_level", "spec.experiment")
_NOT_VARIANT_PREFIXES = ("spec.budget.", "spec.tracking.")
#: The user's overrides, recorded only where set: a trial without one ran at the default.
_OVERRIDE_PREFIXES = ("spec.env.settings.", "spec.algorithm_settings.")
#: A trial's value of an override it did not set.
UNSET = "unset"


def _default_spec_params() -> dict:
    """The ``spec.*`` params of the schema's defaults: what a trial that does not record a
    setting (tracked by code older than the setting) ran at, a new setting's default being
    the behaviour from before it."""
    import dataclasses

    from gustrun.schema.spec import (CheckpointSpec, EnvRunnersSpec, EvaluationSpec,
                                     TrialEnvSpec, TrialResourcesSpec)
    from gustrun.tracking import flatten

    return flatten({"env": dataclasses.asdict(TrialEnvSpec()),
                    "checkpoint": dataclasses.asdict(CheckpointSpec()),
                    "evaluation": dataclasses.asdict(EvaluationSpec()),
                    "env_runners": dataclasses.asdict(EnvRunnersSpec()),
                    "resources": dataclasses.asdict(TrialResourcesSpec()),
                    "init_from": None, "init_policy": None, "init_with": []}, "spec")


def label_variants(runs: list[RunData]) -> list[RunData]:
    """Trials of one method that ran with other settings (a probe's ``--set``, another
    store's run) as methods of their own: each such trial's method gets the settings in
    which its method's trials differ, e.g. ``crossq [env.wind_adaptive_floor=0.5]``, so
    that every table and figure shows them side by side rather than as more seeds. Budgets
    and tracking never count. A trial that does not record a setting ran at the schema's
    default (older code), or, for a user's override (``env.settings``,
    ``algorithm_settings``), at the env's or algorithm's default (``unset``); a setting
    neither explains is left out. Where several settings differ, a trial's name gives only
    those it moved from their defaults (``crossq [env.settings.rs_feet_air_time=10]``); a
    trial at every one's default names them all. The fields of an optional group recorded
    one by one (``env.wind_force_adaptive.start``, ...) read ``none`` in a trial without the
    group, and a name gives them as one: ``crossq [env.wind_force_adaptive={levels: [5, 6],
    start: 0.5}]`` or ``crossq [env.wind_force_adaptive=none]``."""
    from dataclasses import replace

    defaults = _default_spec_params()

    def group(key: str) -> Optional[str]:
        """The optional group (one whose default is None) ``key`` is a field of, if any."""
        head = key.rpartition(".")[0]
        while head:
            if defaults.get(head) == "null":
                return head
            head = head.rpartition(".")[0]
        return None

    def default(key: str) -> Optional[str]:
        if key.startswith(_OVERRIDE_PREFIXES):
            return UNSET
        return defaults.get(key, "null" if group(key) else None)

    def value(r: RunData, key: str) -> Optional[str]:
        return r.spec[key] if key in r.spec else default(key)

    def shown(v: str) -> str:
        return "none" if v in ("null", "None") else v

    groups = defaultdict(list)
    for r in runs:
        groups[r.method].append(r)
    out = {id(r): r for r in runs}
    for method, trials in groups.items():
        varying = []
        for key in sorted(set().union(*(r.spec for r in trials))):
            if key in _NOT_VARIANTS or key.startswith(_NOT_VARIANT_PREFIXES):
                continue
            values = [value(r, key) for r in trials]
            if None not in values and len(set(values)) > 1:
                varying.append(key)
        if not varying:
            continue
        for r in trials:
            # with several settings varying, a trial is named by those it moved from the
            # default (a trial at the defaults of them all, by them all)
            named = [k for k in varying if value(r, k) != default(k)] if len(varying) > 1 else []
            parts: dict[str, list] = {}  # a name's part -> the group's fields in it
            for k in named or varying:
                parts.setdefault(group(k) or k, []).append(k)
            label = ", ".join(f"{part[len(SPEC_PREFIX):]}={_group_label(part, keys, r, value)}"
                              if group(keys[0]) else
                              f"{part[len(SPEC_PREFIX):]}={shown(value(r, part))}"
                              for part, keys in parts.items())
            out[id(r)] = replace(r, method=f"{method} [{label}]")
    return [out[id(r)] for r in runs]


def _group_label(part: str, keys: list, r: RunData, value) -> str:
    """An optional group's fields in a variant's name: ``{field: value, ...}``, or ``none``
    where the trial ran without the group."""
    fields = {k[len(part) + 1:]: value(r, k) for k in keys}
    if all(v in ("null", "None") for v in fields.values()):
        return "none"
    return "{" + ", ".join(f"{name}: {v}" for name, v in fields.items()) + "}"


def methods_in_order(runs: list[RunData]) -> list[str]:
    found = {r.method for r in runs}
    return [m for m in _ORDER if m in found] + sorted(found - set(_ORDER))


def env_steps_of_episodes(r: RunData, episodes: np.ndarray) -> Optional[np.ndarray]:
    """Env steps at the end of each episode, interpolated from the per-iteration counters."""
    if r.iter_episodes.size == 0:
        return None
    xp = np.concatenate([[0.0], r.iter_episodes.astype(float)])
    fp = np.concatenate([[0.0], r.iter_env_steps.astype(float)])
    return np.interp(episodes, xp, fp)


def return_band(runs: list[RunData], window: int, grid: np.ndarray) -> Optional[tuple]:
    """(mean, min, max) over the runs of their ``window``-episode mean return at each env
    step of ``grid``: a run's value at a step is that of the last episode it had ended by
    then. NaN at steps some run had not reached (or before its first episode ended); None
    if no run has per-iteration env steps."""
    curves = []
    for r in runs:
        x = env_steps_of_episodes(r, np.arange(1, r.returns.size + 1)) if r.returns.size else None
        if x is None:
            continue
        y = running_mean(r.returns, window)
        i = np.searchsorted(x, grid, side="right") - 1
        v = np.where(i >= 0, y[np.clip(i, 0, None)], np.nan)
        v[grid > r.iter_env_steps[-1]] = np.nan
        curves.append(v)
    if not curves:
        return None
    c = np.vstack(curves)  # NaN propagates: a step counts only where every run has a value
    return c.mean(axis=0), c.min(axis=0), c.max(axis=0)


def by_method_level(runs: list[RunData], name: str, chosen: str = "kept") -> dict:
    """{method: {tested level: [value per seed]}} of one evaluation metric, of the kept
    checkpoints or (``chosen="test"``) of the best by test."""
    out: dict = {}
    for method in methods_in_order(runs):
        by_level = defaultdict(list)
        for r in runs:
            if r.method != method:
                continue
            for level, values in r.tested(chosen).items():
                v = values.get(name)
                if v is not None and np.isfinite(v):
                    by_level[level].append(float(v))
        if by_level:
            out[method] = dict(by_level)
    return out
