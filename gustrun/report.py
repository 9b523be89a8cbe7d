"""The paper's figures and Table 3, redrawn from the tracked MLflow runs alone.

``gustwind report EXPERIMENT`` reads the trial runs of an MLflow experiment (by default those
of its latest ``gustwind train`` grid; ``all_grids`` takes every one) and writes:

- ``reward_curves_<method>.png`` (Figures 6-11): one panel per wind level; each seed's raw
  per-episode returns pale, its 100-episode running mean dark;
- ``distance.png`` (Figure 12): distance walked in 10 s (left) and survival rate (right) of
  the best checkpoint against wind level, one line per method, mean over seeds with the
  seeds' standard deviation as error bars and each seed as a dot. The levels are those the
  checkpoints were tested at: ``eval/level<L>/...`` where the grid set
  ``evaluation.wind_levels`` (trained at one level, tested at several), else each trial's
  own level (``eval/...``, one grid per level as in the paper);
- ``figure12.md``: the same numbers as a table, with the share of evaluation episodes that
  are stable walking (``gustrun.evaluate.WALKING``) and the mean forward speed;
- ``table3.md`` (Table 3): per method, the episode at which the ``window``-episode running
  mean return first reaches ``threshold`` (135) at wind level 3, mean and spread over seeds,
  and how many seeds reached it at all; the paper's figure beside it.

Choices where the paper is silent: the threshold applies to the 100-episode running mean
(the dark line of Figures 6-11; a single lucky episode does not count), over full windows
only, so the earliest possible answer is episode 100; seeds that never reach it are
counted as "not reached", not averaged in. All of it is then logged to MLflow as artifacts
of the grid's parent run (``report/``).
"""
from __future__ import annotations
from gustrun import metric_names as N

import os
from collections import defaultdict
from dataclasses import dataclass, field
from typing import Optional

import numpy as np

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

    def tested(self) -> dict:
        """Evaluation metrics by the level they were measured at (see the module doc)."""
        if self.eval_by_level:
            return self.eval_by_level
        if self.eval_distance_m is None:
            return {}
        return {self.wind_level: {"distance_m_mean": self.eval_distance_m,
                                  "survival_rate": self.eval_survival}}


def eval_metrics_by_level(metrics: dict) -> dict:
    """{level: {name: value}} from ``eval/level<L>/<name>`` metric keys."""
    out: dict = defaultdict(dict)
    for key, value in metrics.items():
        if key.startswith(N.EVAL_LEVEL_PREFIX):
            level, _, name = key[len(N.EVAL_LEVEL_PREFIX):].partition("/")
            if level.isdigit() and name:
                out[int(level)][name] = value
    return dict(out)


@dataclass
class Table3Row:
    method: str
    runs: int
    reached: list[int] = field(default_factory=list)
    reached_env_steps: list[float] = field(default_factory=list)
    reached_seconds: list[float] = field(default_factory=list)
    #: per seed: best running mean (full windows, else over all episodes), episodes, env
    #: steps and training seconds at the end
    best_mean: list[float] = field(default_factory=list)
    episodes: list[int] = field(default_factory=list)
    env_steps: list[float] = field(default_factory=list)
    seconds: list[float] = field(default_factory=list)

    @property
    def mean(self) -> float:
        return float(np.mean(self.reached)) if self.reached else float("nan")

    @property
    def std(self) -> float:
        return float(np.std(self.reached)) if self.reached else float("nan")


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


def _history(client, run_id: str, key: str) -> np.ndarray:
    hist = sorted(client.get_metric_history(run_id, key), key=lambda m: m.step)
    return np.array([m.value for m in hist], dtype=float)


def _iteration_history(client, run_id: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(episodes, env steps, seconds) at each iteration, from the iteration metrics."""
    steps = sorted(client.get_metric_history(run_id, N.TRAIN_ENV_STEPS), key=lambda m: m.step)
    secs = {m.step: m.value for m in client.get_metric_history(run_id, N.TIME_TOTAL_S)}
    episodes = np.array([m.step for m in steps], dtype=float)
    return (episodes, np.array([m.value for m in steps], dtype=float),
            np.array([secs.get(m.step, np.nan) for m in steps], dtype=float))


def plot_run_curve(client, run_id: str, path: str, *, title: str = "") -> bool:
    """One run's learning curve (raw pale, 100-episode mean dark) as a PNG; False if no data."""
    returns = _history(client, run_id, N.EPISODE_RETURN)
    if returns.size == 0:
        return False
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6, 3.5))
    x = np.arange(1, returns.size + 1)
    line, = ax.plot(x, returns, alpha=0.25, lw=0.8)
    ax.plot(x, running_mean(returns, DEFAULT_WINDOW), color=line.get_color(), lw=2,
            label=f"{DEFAULT_WINDOW}-episode mean")
    ax.set_xlabel("episode")
    ax.set_ylabel("episode return")
    ax.set_title(title)
    ax.legend(loc="lower right")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return True


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def load_runs(client, experiment_name: str, *, all_grids: bool = False):
    """(experiment_id, parent run id or None, [RunData]) of the experiment's trial runs."""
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
    data = []
    for r in runs:
        tags = r.data.tags
        data.append(RunData(
            run_id=r.info.run_id, method=tags.get("method", "?"),
            wind_level=int(tags.get("wind_level", -1)), seed=int(tags.get("seed", -1)),
            returns=_history(client, r.info.run_id, N.EPISODE_RETURN),
            eval_distance_m=r.data.metrics.get(N.EVAL_DISTANCE_M_MEAN),
            eval_survival=r.data.metrics.get(N.EVAL_SURVIVAL_RATE),
            eval_by_level=eval_metrics_by_level(r.data.metrics),
            **dict(zip(("iter_episodes", "iter_env_steps", "iter_seconds"),
                       _iteration_history(client, r.info.run_id))),
        ))
    return exp.experiment_id, parent, data


def _methods(runs: list[RunData]) -> list[str]:
    found = {r.method for r in runs}
    return [m for m in _ORDER if m in found] + sorted(found - set(_ORDER))


def _env_steps_of_episodes(r: RunData, episodes: np.ndarray) -> Optional[np.ndarray]:
    """Env steps at the end of each episode, interpolated from the per-iteration counters."""
    if r.iter_episodes.size == 0:
        return None
    xp = np.concatenate([[0.0], r.iter_episodes.astype(float)])
    fp = np.concatenate([[0.0], r.iter_env_steps.astype(float)])
    return np.interp(episodes, xp, fp)


def plot_reward_curves(runs: list[RunData], out_dir: str, window: int,
                       x_axis: str = "episodes") -> list[str]:
    """Figures 6-11 against episodes (the paper's axis) or against env steps (``x_axis=
    "env_steps"``: methods differ about 4x in steps per episode, so this is the fair one)."""
    plt = _pyplot()
    paths = []
    for method in _methods(runs):
        mine = [r for r in runs if r.method == method]
        levels = sorted({r.wind_level for r in mine})
        fig, axes = plt.subplots(1, len(levels), figsize=(4.2 * len(levels), 3.4), squeeze=False,
                                 sharey=True)
        for ax, level in zip(axes[0], levels):
            for r in sorted((r for r in mine if r.wind_level == level), key=lambda r: r.seed):
                if r.returns.size == 0:
                    continue
                x = np.arange(1, r.returns.size + 1)
                if x_axis == "env_steps":
                    x = _env_steps_of_episodes(r, x)
                    if x is None:
                        continue
                line, = ax.plot(x, r.returns, alpha=0.2, lw=0.7)
                ax.plot(x, running_mean(r.returns, window), color=line.get_color(), lw=1.8,
                        label=f"seed {r.seed}")
            ax.set_title(f"wind level {level}")
            ax.set_xlabel("env steps" if x_axis == "env_steps" else "episode")
            ax.legend(loc="lower right", fontsize=7)
        axes[0][0].set_ylabel("episode return")
        title = METHOD_TITLES.get(method, method)
        what = f"raw returns (pale), {window}-episode mean (dark)"
        # one narrow panel: two title lines, so the title fits the figure
        fig.suptitle(f"{title}: {what}" if len(levels) > 1 else f"{title}\n{what}", fontsize=10)
        fig.tight_layout()
        suffix = "_env_steps" if x_axis == "env_steps" else ""
        path = os.path.join(out_dir, f"reward_curves_{method}{suffix}.png")
        fig.savefig(path, dpi=110)
        plt.close(fig)
        paths.append(path)
    return paths


def _mean_std(values, fmt="{:.0f}") -> str:
    """'m' for one value, 'm +- s' (mean, std) for several, '-' for none."""
    if not values:
        return "-"
    if len(values) == 1:
        return fmt.format(values[0])
    return f"{fmt.format(np.mean(values))} +- {fmt.format(np.std(values))}"


def _by_method_level(runs: list[RunData], name: str) -> dict:
    """{method: {tested level: [value per seed]}} of one evaluation metric."""
    out: dict = {}
    for method in _methods(runs):
        by_level = defaultdict(list)
        for r in runs:
            if r.method != method:
                continue
            for level, values in r.tested().items():
                v = values.get(name)
                if v is not None and np.isfinite(v):
                    by_level[level].append(float(v))
        if by_level:
            out[method] = dict(by_level)
    return out


def plot_distance(runs: list[RunData], out_dir: str) -> Optional[str]:
    distance = _by_method_level(runs, "distance_m_mean")
    if not distance:
        return None
    survival = _by_method_level(runs, "survival_rate")
    plt = _pyplot()
    fig, (ax, ax_s) = plt.subplots(1, 2, figsize=(10, 4))
    for method, by_level in distance.items():
        levels = sorted(by_level)
        bar = ax.errorbar(levels, [np.mean(by_level[lv]) for lv in levels],
                          yerr=[np.std(by_level[lv]) for lv in levels], marker="o", capsize=3,
                          label=METHOD_TITLES.get(method, method))
        color = bar[0].get_color()
        for lv in levels:
            ax.scatter([lv] * len(by_level[lv]), by_level[lv], s=8, alpha=0.4, color=color)
        surv = survival.get(method, {})
        if surv:
            ls = sorted(surv)
            ax_s.errorbar(ls, [np.mean(surv[lv]) for lv in ls], yerr=[np.std(surv[lv]) for lv in ls],
                          marker="o", capsize=3, color=color, label=METHOD_TITLES.get(method, method))
    for a in (ax, ax_s):
        a.set_xlabel("wind level (Beaufort)")
        a.xaxis.set_major_locator(plt.MaxNLocator(integer=True))
    ax.set_ylabel("distance walked in 10 s (m)")
    ax.set_title("Best checkpoint, deterministic policy")
    ax_s.set_ylabel("survival rate (10 s without a fall)")
    ax_s.set_ylim(-0.05, 1.05)
    ax_s.set_title("mean +- std over seeds")
    ax.legend(fontsize=7)
    fig.tight_layout()
    path = os.path.join(out_dir, "distance.png")
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def figure12_markdown(runs: list[RunData]) -> Optional[str]:
    """Figure 12's numbers per method and tested level, mean +- std over seeds."""
    distance = _by_method_level(runs, "distance_m_mean")
    if not distance:
        return None
    other = {name: _by_method_level(runs, name)
             for name in ("survival_rate", "walking_rate", "speed_mps_mean")}

    m, pct = "{:.3f}", "{:.0%}"
    lines = [
        "# Figure 12: the best checkpoint's test, by wind level",
        "",
        "Deterministic policy, seeded 10 s episodes; each cell is the mean +- std over seeds of "
        "the per-seed means. Stable walking: `gustrun.evaluate.WALKING` (survives, a foot on "
        "the ground >= 90 % of steps, >= 3 alternating steps, 0.05 m/s < mean speed <= "
        "sqrt(0.5 g L), abs(y) <= 0.5 m).",
        "",
        "| Method | Wind level | Seeds | Distance in 10 s (m) | Survival | Stable walking | Speed (m/s) |",
        "| --- | ---: | ---: | ---: | ---: | ---: | ---: |",
    ]
    for method, by_level in distance.items():
        for level in sorted(by_level):
            get = lambda name: other[name].get(method, {}).get(level, [])  # noqa: E731
            lines.append(f"| {METHOD_TITLES.get(method, method)} | {level} | {len(by_level[level])} | "
                         f"{_mean_std(by_level[level], m)} | {_mean_std(get('survival_rate'), pct)} | "
                         f"{_mean_std(get('walking_rate'), pct)} | {_mean_std(get('speed_mps_mean'), m)} |")
    return "\n".join(lines) + "\n"


def table3(runs: list[RunData], threshold: float, window: int,
           wind_level: int = TABLE3_WIND_LEVEL) -> list[Table3Row]:
    rows = []
    for method in _methods(runs):
        mine = [r for r in runs if r.method == method and r.wind_level == wind_level]
        if not mine:
            continue
        row = Table3Row(method, len(mine))
        for r in mine:
            hit = episodes_to_threshold(r.returns, threshold, window)
            if hit is not None:
                row.reached.append(hit)
                steps, secs = r.at_episode(hit)
                if steps is not None:
                    row.reached_env_steps.append(steps)
                if secs is not None and np.isfinite(secs):
                    row.reached_seconds.append(secs)
            if r.returns.size:
                mean = running_mean(r.returns, window)
                row.best_mean.append(float(mean[window - 1:].max() if r.returns.size >= window
                                           else mean.max()))
            row.episodes.append(int(r.returns.size))
            if r.iter_env_steps.size:
                row.env_steps.append(float(r.iter_env_steps[-1]))
            if r.iter_seconds.size and np.isfinite(r.iter_seconds[-1]):
                row.seconds.append(float(r.iter_seconds[-1]))
        rows.append(row)
    return rows


def table3_markdown(rows: list[Table3Row], threshold: float, window: int,
                    wind_level: int = TABLE3_WIND_LEVEL) -> str:
    lines = [
        f"# Table 3: episodes to first reach reward {threshold:g} at wind level {wind_level}",
        "",
        f"Episode at which the {window}-episode running mean return first reaches {threshold:g} "
        "(full windows only), over seeds. Paper: Zhang et al. 2024, Table 3 (one run per method).",
        "",
        "| Method | Seeds | Reached | Episodes (mean) | Std | Min | Max | Paper | Env steps | Training s |",
        "| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |",
    ]
    for row in rows:
        if row.reached:
            stats = (f"{row.mean:.0f}", f"{row.std:.0f}", str(min(row.reached)), str(max(row.reached)))
        else:
            stats = ("not reached", "-", "-", "-")
        paper = PAPER_TABLE3.get(row.method)
        lines.append(f"| {METHOD_TITLES.get(row.method, row.method)} | {row.runs} | "
                     f"{len(row.reached)}/{row.runs} | " + " | ".join(stats) +
                     f" | {paper if paper is not None else 'not reached'} | "
                     f"{_mean_std(row.reached_env_steps)} | {_mean_std(row.reached_seconds)} |")
    lines += [
        "",
        "Env steps and training seconds to the threshold are those at the end of the training "
        "iteration in which it was reached (mean +- std over the seeds that reached it).",
        "",
        "## Where each method got to",
        "",
        f"Per seed, then mean +- std over seeds: the best {window}-episode running mean return "
        f"(full windows; over all episodes if fewer), and the budget used.",
        "",
        f"| Method | Seeds | Best return({window}) | Episodes | Env steps | Training s |",
        "| --- | ---: | ---: | ---: | ---: | ---: |",
    ]
    for row in rows:
        lines.append(f"| {METHOD_TITLES.get(row.method, row.method)} | {row.runs} | "
                     f"{_mean_std(row.best_mean, '{:.2f}')} | {_mean_std(row.episodes)} | "
                     f"{_mean_std(row.env_steps)} | {_mean_std(row.seconds)} |")
    return "\n".join(lines) + "\n"


def make_report(
    experiment: str,
    *,
    tracking_uri: Optional[str] = None,
    out_dir: Optional[str] = None,
    threshold: Optional[float] = None,
    window: Optional[int] = None,
    log_to_mlflow: bool = True,
    all_grids: bool = False,
) -> list[str]:
    """Write the report files for ``experiment`` (name or YAML path); returns their paths."""
    from mlflow.tracking import MlflowClient

    from gustrun.tracking import check_reachable, resolve_tracking_uri

    threshold = DEFAULT_THRESHOLD if threshold is None else float(threshold)
    window = DEFAULT_WINDOW if window is None else int(window)
    if window < 1:
        raise ReportError(f"--window must be >= 1, got {window}")
    name = experiment
    if experiment.endswith((".yaml", ".yml")):
        from gustrun.schema import load_experiment

        name = load_experiment(experiment, check_settings=False).experiment_name
    uri = resolve_tracking_uri(tracking_uri)
    if uri.startswith("sqlite:///") and not os.path.exists(uri[len("sqlite:///"):]):
        # Reading a store that is not there would create an empty one (MLflow makes the file).
        raise ReportError(f"no tracking store at {uri[len('sqlite:///'):]}: nothing to report; "
                          "give --tracking-uri of the store the runs were tracked in")
    check_reachable(uri)
    client = MlflowClient(uri)
    experiment_id, parent, runs = load_runs(client, name, all_grids=all_grids)
    out_dir = os.path.abspath(out_dir or os.path.join("reports", name))
    os.makedirs(out_dir, exist_ok=True)

    paths = plot_reward_curves(runs, out_dir, window)
    paths += plot_reward_curves(runs, out_dir, window, x_axis="env_steps")
    dist = plot_distance(runs, out_dir)
    if dist:
        paths.append(dist)
    fig12 = figure12_markdown(runs)
    if fig12:
        path = os.path.join(out_dir, "figure12.md")
        with open(path, "w") as f:
            f.write(fig12)
        paths.append(path)
    rows = table3(runs, threshold, window)
    md = os.path.join(out_dir, "table3.md")
    with open(md, "w") as f:
        if rows:
            f.write(table3_markdown(rows, threshold, window))
        else:
            f.write(f"# Table 3\n\nNo trial ran at wind level {TABLE3_WIND_LEVEL}.\n")
    paths.append(md)
    if log_to_mlflow:
        target = parent
        if target is None:
            target = client.create_run(experiment_id, run_name=f"{name} report",
                                       tags={"role": "report"}).info.run_id
        for p in paths:
            client.log_artifact(target, p, "report")
    return paths
