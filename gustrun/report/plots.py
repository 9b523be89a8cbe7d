"""Figures 6-11 (reward curves), Figure 12 (distance and survival) and one run's curve, as PNGs."""
from __future__ import annotations

import os
import re
from typing import Optional

import numpy as np

from gustrun import metric_names as N
from gustrun.report.runs import (
    DEFAULT_WINDOW, METHOD_TITLES, RunData, by_method_level, env_steps_of_episodes,
    methods_in_order, metric_history, return_band, running_mean,
)



def file_safe(name: str) -> str:
    """A method's name as a file name: a variant's settings (``crossq [env.x=0.5, y=[1, 2]]``)
    as ``crossq_env.x=0.5_y=1_2``: letters, digits and ``._=-`` only."""
    text = re.sub(r"[\[\](){}\s,]+", "_", name).strip("_").replace("=_", "=")
    return re.sub(r"[^A-Za-z0-9._=-]+", "-", text)


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_run_curve(client, run_id: str, path: str, *, title: str = "") -> bool:
    """One run's learning curve (raw pale, 100-episode mean dark) as a PNG; False if no data."""
    returns = metric_history(client, run_id, N.EPISODE_RETURN)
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


def plot_reward_curves(runs: list[RunData], out_dir: str, window: int,
                       x_axis: str = "episodes") -> list[str]:
    """Figures 6-11 against episodes (the paper's axis) or against env steps (``x_axis=
    "env_steps"``: methods differ much in steps per episode, so this is the fair one)."""
    plt = _pyplot()
    paths = []
    for method in methods_in_order(runs):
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
                    x = env_steps_of_episodes(r, x)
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
        path = os.path.join(out_dir, f"reward_curves_{file_safe(method)}{suffix}.png")
        fig.savefig(path, dpi=110)
        plt.close(fig)
        paths.append(path)
    return paths


def plot_methods(runs: list[RunData], out_dir: str, window: int) -> Optional[str]:
    """Every method in one plot against env steps (an ablation's curves side by side): the
    mean over seeds of the ``window``-episode return, the seeds' range shaded; and, where
    checkpoints were tested (checkpoint.select: test), each seed's tested walking rate.
    One row per training wind level; None with fewer than two methods."""
    methods = methods_in_order(runs)
    if len(methods) < 2:
        return None
    levels = sorted({r.wind_level for r in runs})
    tested = any(r.test_walking_rate.size for r in runs)
    plt = _pyplot()
    cols = 2 if tested else 1
    fig, axes = plt.subplots(len(levels), cols, figsize=(6.2 * cols, 3.8 * len(levels)),
                             squeeze=False)
    # distinct colours for up to 20 methods (an ablation has many)
    palette = plt.get_cmap("tab10" if len(methods) <= 10 else "tab20")
    for row, level in zip(axes, levels):
        at_level = [r for r in runs if r.wind_level == level]
        reached = max((float(r.iter_env_steps[-1]) for r in at_level if r.iter_env_steps.size),
                      default=0.0)
        grid = np.linspace(0.0, reached, 300)
        for k, method in enumerate(methods):
            mine = [r for r in at_level if r.method == method]
            if not mine:
                continue
            color = palette(k)
            label = f"{METHOD_TITLES.get(method, method)} ({len(mine)} seed{'s' * (len(mine) > 1)})"
            band = return_band(mine, window, grid) if reached else None
            if band is not None:
                mean, low, high = band
                row[0].plot(grid, mean, color=color, lw=1.6, label=label)
                if len(mine) > 1:
                    row[0].fill_between(grid, low, high, color=color, alpha=0.15, lw=0)
            if tested:
                for r in mine:
                    x = env_steps_of_episodes(r, r.test_at_episodes)
                    if x is not None and r.test_walking_rate.size:
                        row[1].plot(x, r.test_walking_rate, color=color, marker="o", ms=3,
                                    lw=1, alpha=0.8, label=label if r is mine[0] else None)
        row[0].set_title(f"wind level {level}: {window}-episode mean return, mean over seeds "
                         "(range shaded)", fontsize=9)
        row[0].set_xlabel("env steps")
        row[0].set_ylabel("episode return")
        row[0].legend(fontsize=7, loc="upper left")
        if tested:
            row[1].set_title(f"wind level {level}: checkpoint tests, share of episodes "
                             "that walked", fontsize=9)
            row[1].set_xlabel("env steps")
            row[1].set_ylabel("walking rate")
            row[1].set_ylim(-0.05, 1.05)
            row[1].legend(fontsize=7, loc="upper left")
    fig.tight_layout()
    path = os.path.join(out_dir, "methods_env_steps.png")
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_distance(runs: list[RunData], out_dir: str) -> Optional[str]:
    distance = by_method_level(runs, "distance_m_mean")
    if not distance:
        return None
    survival = by_method_level(runs, "survival_rate")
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
