"""Probe (issue 13): test every new checkpoint of a running trial for stable walking.

    nice -n 19 .venv/bin/python scripts/watch_walking.py TRIAL_DIR --out walking.jsonl \
        [--episodes 10] [--wind-level 3] [--poll 30]

Trials keep only their best and latest checkpoints, so the env steps at which the
deterministic policy first walked would be lost after training. This polls TRIAL_DIR, and
each checkpoint it has not seen yet runs ``gustrun.evaluate.evaluate_checkpoint`` (seeds
10000 on) and appends one JSON line: the checkpoint, its env steps and episodes, and the
verdict (walked_fraction, survived_fraction, distance, speed, return, alternating steps).
It stops when the trial's ``result.json`` says done and every checkpoint is tested, or on
Ctrl-C.
"""
from __future__ import annotations

import argparse
import json
import os
import time

from gustwind.config import add_wind_level_option


def _done(trial_dir: str) -> bool:
    path = os.path.join(trial_dir, "result.json")
    try:
        with open(path) as fh:
            lines = fh.read().splitlines()
        return bool(lines) and bool(json.loads(lines[-1]).get("done"))
    except (OSError, ValueError):
        return False


def main(argv=None) -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("trial_dir")
    ap.add_argument("--out", required=True)
    ap.add_argument("--episodes", type=int, default=10)
    add_wind_level_option(ap)
    ap.add_argument("--poll", type=float, default=30.0)
    args = ap.parse_args(argv)

    from gustrun.evaluate import read_checkpoint_state, evaluate_checkpoint

    seen = set()
    if os.path.exists(args.out):
        with open(args.out) as fh:
            seen = {json.loads(line)["checkpoint_env_steps"] for line in fh if line.strip()}
    while True:
        names = sorted(n for n in os.listdir(args.trial_dir) if n.startswith("checkpoint_"))
        fresh = []
        for name in names:
            path = os.path.join(args.trial_dir, name)
            state = read_checkpoint_state(path)
            steps = state.get("env_steps")
            if steps is None or steps in seen:
                continue
            fresh.append((steps, path, state))
        for steps, path, state in sorted(fresh):
            try:
                summary = evaluate_checkpoint(path, wind_level=args.wind_level,
                                              episodes=args.episodes)
            except Exception as e:  # noqa: BLE001  (pruned by Tune while we read it)
                print(f"skip {path}: {e}", flush=True)
                continue
            seen.add(steps)
            row = {"checkpoint": os.path.basename(path), "checkpoint_env_steps": steps,
                   "episodes_trained": state.get("episodes"), "time": time.time(),
                   **summary.verdict()}
            with open(args.out, "a") as fh:
                fh.write(json.dumps(row) + "\n")
            print(json.dumps(row), flush=True)
        if _done(args.trial_dir) and not fresh:
            return
        time.sleep(args.poll)


if __name__ == "__main__":
    main()
