"""Probe plot (issue 13): learning curves of several trials side by side, against env steps.

    .venv/bin/python scripts/plot_probes.py --out docs/results/issue13/probes.png \
        LABEL=TRIAL_DIR [LABEL=TRIAL_DIR ...] [--walking LABEL=walking.jsonl ...]

Reads each trial's Tune ``result.json`` (one row per iteration: the tracked per-iteration
means of the training episodes) and draws four panels against env steps: mean training
episode length, distance, alternating steps, and return(100). ``--walking`` adds the
deterministic policy's walking rate per checkpoint (scripts/watch_walking.py output) as a
fifth panel.
"""
from __future__ import annotations

import argparse
import json
import os


def _curve(trial_dir: str):
    xs, rows = [], []
    with open(os.path.join(trial_dir, "result.json")) as fh:
        for line in fh:
            t = json.loads(line)["tracked"]
            xs.append(t["train/env_steps"])
            rows.append(t)
    return xs, rows


def main(argv=None) -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("trials", nargs="+", metavar="LABEL=TRIAL_DIR")
    ap.add_argument("--walking", action="append", default=[], metavar="LABEL=JSONL",
                    help="LABEL as one of the trials' (same colour)")
    ap.add_argument("--out", required=True)
    ap.add_argument("--title", default="Variant D on MathWorks' joint regime, wind level 3, seed 0")
    args = ap.parse_args(argv)

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    panels = [("train/episode_length_mean", "training episode length (steps)"),
              ("env/distance_m", "training episode distance (m)"),
              ("env/alternating_steps", "alternating steps per episode"),
              ("train/episode_return_mean_100", "return(100)")]
    n = len(panels) + (1 if args.walking else 0)
    fig, axes = plt.subplots(1, n, figsize=(4.2 * n, 3.6))
    colors = {}
    for i, item in enumerate(args.trials):
        label, _, path = item.partition("=")
        colors[label] = f"C{i}"
        xs, rows = _curve(path)
        for ax, (key, _) in zip(axes, panels):
            ax.plot([x / 1000 for x in xs], [r.get(key, float("nan")) for r in rows], label=label,
                    color=colors[label])
    for ax, (_, title) in zip(axes, panels):
        ax.set_title(title, fontsize=9)
        ax.set_xlabel("env steps (thousands)")
        ax.grid(alpha=0.3)
    if args.walking:
        ax = axes[-1]
        for item in args.walking:
            label, _, path = item.partition("=")
            with open(path) as fh:
                rows = [json.loads(line) for line in fh if line.strip()]
            rows.sort(key=lambda r: r["checkpoint_env_steps"])
            ax.plot([r["checkpoint_env_steps"] / 1000 for r in rows],
                    [r["walked_fraction"] for r in rows], marker="o", label=label,
                    color=colors.get(label))
        ax.set_title("deterministic policy: walked (of 10)", fontsize=9)
        ax.set_xlabel("env steps (thousands)")
        ax.set_ylim(-0.05, 1.05)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    fig.suptitle(args.title, fontsize=10)
    fig.tight_layout()
    os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
    fig.savefig(args.out, dpi=110)
    print(args.out)


if __name__ == "__main__":
    main()
