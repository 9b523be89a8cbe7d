"""Learnability table (issue 11 item 5): per trial, the training curve at set env steps and the
first checkpoints at which the deterministic policy stands, steps and walks.

    .venv/bin/python scripts/learnability_table.py [--at 50000 100000 150000] \
        "LABEL=TRIAL_DIR=walking.jsonl" [...]

TRIAL_DIR's ``result.json`` gives the training curve (mean training-episode length and
return(100) of the iteration nearest each ``--at``); walking.jsonl (scripts/watch_walking.py:
10 deterministic episodes at level 3 per checkpoint) gives the env steps and episodes of the
first checkpoint that survives 10 s in at least half its episodes ("stands 10 s"), that takes
at least 3 alternating steps on average ("3 alternating steps") and that passes the walking
test in at least 8 of 10 ("walks 8/10"). Prints a Markdown table.
"""
from __future__ import annotations

import argparse
import json
import os


def _curve(trial_dir: str) -> list[dict]:
    with open(os.path.join(trial_dir, "result.json")) as fh:
        return [json.loads(line)["tracked"] for line in fh if line.strip()]


def _walking(path: str) -> list[dict]:
    with open(path) as fh:
        return sorted((json.loads(line) for line in fh if line.strip()),
                      key=lambda r: r["checkpoint_env_steps"])


def _first(rows, test) -> str:
    for r in rows:
        if test(r):
            return f"{r['checkpoint_env_steps']:,} ({r['episodes_trained']:,} ep.)"
    return f"not by {rows[-1]['checkpoint_env_steps']:,}" if rows else "-"


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("trials", nargs="+", metavar="LABEL=TRIAL_DIR=WALKING_JSONL")
    ap.add_argument("--at", type=int, nargs="+", default=[50_000, 100_000])
    args = ap.parse_args(argv)
    head = ["trial"]
    for at in args.at:
        head += [f"ep. length @{at // 1000}k", f"return(100) @{at // 1000}k"]
    head += ["stands 10 s", "3 alternating steps", "walks 8/10"]
    print("| " + " | ".join(head) + " |")
    print("|" + " --- |" * len(head))
    for item in args.trials:
        label, trial_dir, walking = item.split("=")
        curve, rows = _curve(trial_dir), _walking(walking)
        cells = [label]
        for at in args.at:
            near = min(curve, key=lambda t: abs(t["train/env_steps"] - at))
            if abs(near["train/env_steps"] - at) > 5000:
                cells += ["-", "-"]
                continue
            cells += [f"{near.get('train/episode_length_mean', float('nan')):.0f}",
                      f"{near.get('train/episode_return_mean_100', float('nan')):.1f}"]
        cells += [_first(rows, lambda r: r["survived_fraction"] >= 0.5),
                  _first(rows, lambda r: r["alternating_steps_mean"] >= 3),
                  _first(rows, lambda r: r["walked_fraction"] >= 0.8)]
        print("| " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
