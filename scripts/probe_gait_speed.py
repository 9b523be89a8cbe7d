"""Probe (issue 7): how fast can this robot walk at all? The scripted PD gait
(gustwind.sanity) with longer strides and shorter periods, no learning.

For each (period, stride) it prints survival, distance in 10 s, the share of steps with a
foot on the ground, alternating steps and the reshaped-reward return, so the reward
threshold (135) can be checked against what a working walking controller earns.
  nice -n 19 .venv/bin/python scripts/probe_gait_speed.py --wind-level 3 --episodes 3
"""
from __future__ import annotations

import argparse
import dataclasses
import itertools

import numpy as np

from gustwind import info_keys as K
from gustwind.sanity import GaitConfig, survival
from gustwind.config import add_wind_level_option


def run(level: int, gait: GaitConfig, episodes: int, seed: int, settings: dict) -> dict:
    """Means over the episodes of gustwind.sanity.survival's per-episode summaries."""
    # The figures of docs/results/README.md section 2 were measured on geared (the default
    # then); --set profile=mathworks runs the same probe on the paper's robot.
    rows = survival(level, episodes=episodes, seed=seed, gait=gait,
                    **{"profile": "geared", **settings})
    mean = lambda xs: float(np.mean(list(xs)))  # noqa: E731
    return dict(survived=mean(r["end"] == K.TERMINATION_TIME_LIMIT for r in rows),
                dist=mean(r["distance_m"] for r in rows), ret=mean(r["return"] for r in rows),
                acc=mean(r["reward_terms"].get("joint_acceleration", 0.0) for r in rows),
                ground=mean(1 - r["flight_fraction"] for r in rows),
                alt=mean(r["alternating_steps"] for r in rows),
                steps=mean(r["survived_s"] / gait.control_period_s for r in rows))


def main() -> None:
    ap = argparse.ArgumentParser()
    add_wind_level_option(ap)
    ap.add_argument("--episodes", type=int, default=3)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--periods", default="0.6,0.4,0.3")
    ap.add_argument("--strides", default="0.04,0.1,0.2,0.3")
    ap.add_argument("--lifts", default="0.2")
    ap.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                    help="an env setting (gustwind.config), e.g. joint_accel_unit_rad_s2=300")
    args = ap.parse_args()
    settings = {k: float(v) for k, v in (kv.split("=", 1) for kv in args.set)}
    print(f"wind level {args.wind_level}, {args.episodes} seeded episodes each, env settings {settings}")
    print("period_s stride_rad lift_rad | survival steps distance_m speed_mps ground alt return joint_acc_term")
    grid = itertools.product(map(float, args.periods.split(",")), map(float, args.strides.split(",")),
                             map(float, args.lifts.split(",")))
    for period, stride, lift in grid:
        gait = dataclasses.replace(GaitConfig(), period_s=period, stride_rad=stride, lift_rad=lift)
        s = run(args.wind_level, gait, args.episodes, args.seed, settings)
        print(f"{period:8.2f} {stride:10.2f} {lift:8.2f} | {s['survived']:8.0%} {s['steps']:5.0f} "
              f"{s['dist']:10.3f} {s['dist'] / (s['steps'] * 0.025):9.3f} {s['ground']:6.2f} "
              f"{s['alt']:3.0f} {s['ret']:7.1f} {s['acc']:8.1f}", flush=True)


if __name__ == "__main__":
    main()
