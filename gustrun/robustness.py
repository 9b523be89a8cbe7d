"""The robustness map: one policy tested over Beaufort levels x wind directions.

``gustwind evaluate POLICY --robustness [--wind-level 0 1 ...] [--directions ...] [--out DIR]``
runs,
in every cell (wind level, direction), N seeded deterministic episodes through the one
evaluation rollout (:func:`gustwind.rollout.evaluate_policy`), with the policy's own env
settings and reward, and writes:

- ``robustness.md``: per cell the walked fraction, the survival and the mean distance in 10 s;
- ``robustness.csv`` and ``robustness.json``: the same, machine-readable (one row per cell);
- ``robustness.png``: three heat maps (walked, survived, distance) of level x direction.

Directions are named by where the wind blows to, the walker facing +x: ``to_left`` (+y, the
env's default crosswind), ``to_right`` (-y), ``head`` (against the walk), ``tail`` (with it),
and ``wandering`` (the default crosswind with its direction drifting as an OU process of
:data:`gustwind.wind.WANDER_SIGMA_RAD`). Cells run in ``workers`` processes; a line per finished cell shows
the progress and the time left.
"""
from __future__ import annotations

import csv
import functools
import json
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from typing import Callable, Optional, Sequence

from gustwind.wind import WIND_DIRECTIONS

#: The named wind directions (gustwind.wind's: where each blows to, their env settings).
DIRECTIONS = WIND_DIRECTIONS
DEFAULT_LEVELS = tuple(range(10))
"""Beaufort 0 (calm) .. 9 (strong gale, 22.6 m/s)."""
DEFAULT_EPISODES = 10
DEFAULT_SEED = 30_000
"""First episode seed of every cell: apart from `gustwind evaluate`'s (10,000 on) and the
checkpoint tests' (20,000 on), so the map tests on seeds that no checkpoint choice saw."""


@dataclass(frozen=True)
class Cell:
    wind_level: int
    direction: str
    episodes: int
    walked_fraction: float
    survived_fraction: float
    distance_m_mean: float
    speed_mps_mean: float
    return_mean: float


@functools.lru_cache(maxsize=1)
def _policy(path: str):
    """The policy, loaded once per process (it does not pickle, so each worker loads it; a
    worker drops RLlib's known notices as the driver does)."""
    from algos.console import quiet_known_notices
    from gustrun.evaluate import load_any_policy

    quiet_known_notices()
    return load_any_policy(path)[0]


def _run_cell(path: str, env_kwargs: dict, level: int, direction: str, episodes: int,
              seed: int) -> Cell:
    """One cell's episodes, in this process or a worker."""
    from gustwind.rollout import evaluate_policy

    policy = _policy(path)
    summary = evaluate_policy(policy, {**env_kwargs, **DIRECTIONS[direction]}, wind_level=level,
                              episodes=episodes, seed=seed)
    v = summary.verdict()
    return Cell(level, direction, episodes, v["walked_fraction"], v["survived_fraction"],
                v["distance_m_mean"], v["speed_mps_mean"], v["return_mean"])


def robustness_map(path: str, env_kwargs: dict, *, levels: Sequence[int] = DEFAULT_LEVELS,
                   directions: Sequence[str] = tuple(DIRECTIONS),
                   episodes: int = DEFAULT_EPISODES, seed: int = DEFAULT_SEED, workers: int = 1,
                   progress: Optional[Callable[[str], None]] = None) -> list[Cell]:
    """Every (level, direction) cell of ``path``'s policy on an env made with ``env_kwargs``
    (the policy's own settings and reward, without wind level or direction)."""
    unknown = [d for d in directions if d not in DIRECTIONS]
    if unknown:
        raise ValueError(f"--directions: unknown {unknown}; choose from {list(DIRECTIONS)}")
    jobs = [(int(level), d) for level in levels for d in directions]
    say = progress or (lambda line: print(line, flush=True))
    cells: list[Cell] = []
    start = time.monotonic()

    def report(cell: Cell) -> None:
        cells.append(cell)
        elapsed = time.monotonic() - start
        left = elapsed / len(cells) * (len(jobs) - len(cells))
        say(f"[{len(cells)}/{len(jobs)}] level {cell.wind_level} {cell.direction}: walked "
            f"{round(cell.walked_fraction * cell.episodes)}/{cell.episodes}, survived "
            f"{round(cell.survived_fraction * cell.episodes)}/{cell.episodes}, "
            f"{cell.distance_m_mean:.2f} m  (elapsed {_clock(elapsed)}, left ~{_clock(left)})")

    if workers <= 1:
        for level, d in jobs:
            report(_run_cell(path, env_kwargs, level, d, episodes, seed))
    else:
        import multiprocessing

        # spawn, not fork: the parent may hold torch's threads, which fork does not copy safely.
        with ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("spawn")) as pool:
            futures = [pool.submit(_run_cell, path, env_kwargs, level, d, episodes, seed)
                       for level, d in jobs]
            for future in as_completed(futures):
                report(future.result())
    order = {job: i for i, job in enumerate(jobs)}
    return sorted(cells, key=lambda c: order[(c.wind_level, c.direction)])


def _clock(seconds: float) -> str:
    m, s = divmod(int(round(seconds)), 60)
    return f"{m // 60}h{m % 60:02d}m" if m >= 60 else f"{m}m{s:02d}s"


def write_map(cells: list[Cell], out_dir: str, *, title: str) -> list[str]:
    """robustness.md/.csv/.json/.png in ``out_dir``; returns the paths written."""
    os.makedirs(out_dir, exist_ok=True)
    levels = sorted({c.wind_level for c in cells})
    directions = list(dict.fromkeys(c.direction for c in cells))
    at = {(c.wind_level, c.direction): c for c in cells}
    paths = []

    md = [f"# Robustness map: {title}", "",
          f"Each cell: stable walks / survived of {cells[0].episodes} seeded deterministic "
          "episodes, and the mean distance in 10 s.", "",
          "| Beaufort level | " + " | ".join(directions) + " |",
          "| --- |" + " --- |" * len(directions)]
    for level in levels:
        row = []
        for d in directions:
            c = at.get((level, d))
            row.append("" if c is None else
                       f"{round(c.walked_fraction * c.episodes)} / "
                       f"{round(c.survived_fraction * c.episodes)}, {c.distance_m_mean:.2f} m")
        md.append(f"| {level} | " + " | ".join(row) + " |")
    paths.append(os.path.join(out_dir, "robustness.md"))
    with open(paths[-1], "w") as f:
        f.write("\n".join(md) + "\n")

    fields = list(Cell.__dataclass_fields__)
    paths.append(os.path.join(out_dir, "robustness.csv"))
    with open(paths[-1], "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(fields)
        for c in cells:
            w.writerow([getattr(c, k) for k in fields])
    paths.append(os.path.join(out_dir, "robustness.json"))
    with open(paths[-1], "w") as f:
        json.dump({"title": title, "cells": [c.__dict__ for c in cells]}, f, indent=1)

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    panels = (("walked", "walked_fraction", (0, 1)), ("survived", "survived_fraction", (0, 1)),
              ("distance in 10 s (m)", "distance_m_mean", (0, None)))
    fig, axes = plt.subplots(1, 3, figsize=(4 + 1.1 * len(directions) * 3, 0.45 * len(levels) + 2))
    for ax, (label, key, (lo, hi)) in zip(axes, panels):
        grid = np.array([[getattr(at[(lv, d)], key) if (lv, d) in at else np.nan
                          for d in directions] for lv in levels])
        image = ax.imshow(grid, origin="lower", aspect="auto", cmap="viridis", vmin=lo,
                          vmax=hi if hi is not None else max(float(np.nanmax(grid)), 1e-6))
        ax.set_xticks(range(len(directions)), directions, rotation=30, ha="right")
        ax.set_yticks(range(len(levels)), [str(lv) for lv in levels])
        ax.set_ylabel("Beaufort level")
        ax.set_title(label)
        for i in range(len(levels)):
            for j in range(len(directions)):
                if np.isfinite(grid[i, j]):
                    ax.text(j, i, f"{grid[i, j]:.1f}" if key == "distance_m_mean"
                            else f"{grid[i, j]:.0%}", ha="center", va="center", fontsize=7,
                            color="white" if grid[i, j] < 0.5 * (image.get_clim()[1]) else "black")
        fig.colorbar(image, ax=ax, shrink=0.8)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    paths.append(os.path.join(out_dir, "robustness.png"))
    fig.savefig(paths[-1], dpi=110)
    plt.close(fig)
    return paths


def main_robustness(path: str, *, levels: Sequence[int], directions: Sequence[str],
                    episodes: int, seed: int, workers: int, out_dir: Optional[str],
                    reward: Optional[str] = None, env_settings: Optional[dict] = None) -> int:
    """`gustwind evaluate PATH --robustness`: checks its input, runs the map, writes it;
    returns the exit status (2 with a one-line error before any episode). ``env_settings``
    (gustwind.config fields, evaluate's --set) go over the policy's own settings."""
    from gustrun.evaluate import CheckpointError, load_any_policy, settings_text
    from gustrun.schema import TrialEnvSpec
    from gustwind.config import check_wind_level

    try:
        level_list = [check_wind_level(level, "--wind-level") for level in levels]
        if episodes < 1:
            raise ValueError(f"--episodes must be >= 1, got {episodes}")
        bad = [d for d in directions if d not in DIRECTIONS]
        if bad:
            raise ValueError(f"--directions: unknown {bad}; choose from {list(DIRECTIONS)}")
        _, spec = load_any_policy(path)
    except (ValueError, CheckpointError) as e:
        print(f"gustwind evaluate: {e}", file=sys.stderr)
        return 2
    name = os.path.splitext(os.path.basename(os.path.normpath(path)))[0]
    out_dir = out_dir or os.path.join("reports", "robustness", name)
    settings = dict(env_settings or {})
    with_settings = settings_text(settings)
    print(f"robustness map of {path}: wind levels {', '.join(map(str, level_list))} x "
          f"{', '.join(directions)}, {episodes} episodes a cell (seeds {seed} on), "
          f"{workers} worker(s){with_settings}", flush=True)
    cells = robustness_map(path, {**TrialEnvSpec.of_stored(spec).test_env_kwargs(reward),
                                  **settings},
                           levels=level_list,
                           directions=directions, episodes=episodes, seed=seed, workers=workers)
    for written in write_map(cells, out_dir, title=name + with_settings):
        print(f"wrote {written}")
    return 0
