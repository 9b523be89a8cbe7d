"""Probe (issue 7): gait statistics of a trained checkpoint's deterministic policy.

`gustwind evaluate` reports distance and survival; this adds what tells walking from hopping,
diving or lunging (issue 7's "stable walking" test), per episode and summarised:
survival to 10 s, distance, mean forward speed, max |y|, share of steps with at least one
foot on the ground (1 - flight fraction), alternating steps, return and its reward terms.
  nice -n 19 .venv/bin/python scripts/probe_gait.py CHECKPOINT --wind-level 3 --episodes 10
CHECKPOINT may be a trial directory (its best checkpoint) or a checkpoint_* directory.
"""
from __future__ import annotations

import argparse
import collections

import numpy as np

from gustwind import info_keys as K
from gustwind.env import OBS_FIELDS, GustyBipedEnv
from gustwind.urdf import JOINT_NAMES
from gustrun.evaluate import find_checkpoint, load_policy, walks
from gustrun.schema import TrialEnvSpec
from gustwind.config import add_wind_level_option

def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("checkpoint")
    add_wind_level_option(ap)
    ap.add_argument("--episodes", type=int, default=10)
    ap.add_argument("--seed", type=int, default=10_000)
    args = ap.parse_args()
    ckpt = find_checkpoint(args.checkpoint)
    policy, spec = load_policy(ckpt)
    env_kwargs = TrialEnvSpec.of_stored(spec).env_kwargs()
    env = GustyBipedEnv(wind_level=args.wind_level, **env_kwargs)
    print(f"checkpoint {ckpt}\nenv settings {env_kwargs}, wind level {args.wind_level}")
    rows = []
    terms_total = collections.Counter()
    for i in range(args.episodes):
        obs, info = env.reset(seed=args.seed + i)
        ret, n, done, max_y, peak_v = 0.0, 0, False, 0.0, 0.0
        terms = collections.Counter()
        while not done:
            obs, r, term, trunc, info = env.step(policy(obs))
            ret += r
            n += 1
            max_y = max(max_y, abs(info[K.LATERAL_DEVIATION_M]))
            peak_v = max(peak_v, info[K.FORWARD_SPEED_MPS])
            for k, v in info.items():
                if k.startswith(K.REWARD_TERM_PREFIX):
                    terms[k[len(K.REWARD_TERM_PREFIX):]] += v
            done = term or trunc
        terms_total.update(terms)
        q = obs[OBS_FIELDS["joint_angles_rad"]]
        worst = JOINT_NAMES[int(np.argmax(np.abs(q)))]
        row = dict(steps=n, fell=bool(info[K.FELL]), reason=info[K.TERMINATION_REASON],
                   dist=info[K.DISTANCE_M], speed=info[K.DISTANCE_M] / (n * env.config.physics.control_period_s),
                   peak_v=peak_v, max_abs_y=max_y,
                   ground_share=1.0 - info[K.EPISODE_FLIGHT_FRACTION],
                   alt=info[K.EPISODE_ALTERNATING_STEPS], ret=ret, worst=worst)
        row["walks"] = walks(fell=row["fell"], ground_share=row["ground_share"],
                             alternating_steps=row["alt"], speed_mps=row["speed"],
                             max_abs_y_m=max_y, leg_length_m=env.config.robot.leg_length_m)
        rows.append(row)
        print(f"  ep {i}: steps {n:3d} {row['reason']:<10} dist {row['dist']:+.3f} m  speed "
              f"{row['speed']:+.3f} m/s (peak {peak_v:.2f})  max|y| {max_y:.3f}  ground "
              f"{row['ground_share']:.2f}  alt {row['alt']:2d}  return {ret:8.2f}  "
              f"walks {row['walks']}  largest joint at end {worst} {np.degrees(np.abs(q).max()):.0f} deg")
    a = lambda k: np.mean([r[k] for r in rows])
    print(f"summary: survival {1 - a('fell'):.0%}  steps {a('steps'):.1f}  distance {a('dist'):+.3f} m"
          f"  speed {a('speed'):+.3f} m/s  ground share {a('ground_share'):.3f}  alt steps "
          f"{a('alt'):.1f}  max|y| {a('max_abs_y'):.3f}  return {a('ret'):.2f}  "
          f"walking episodes {sum(r['walks'] for r in rows)}/{len(rows)}")
    print("  reward terms (mean per episode): " + ", ".join(
        f"{k} {v / len(rows):+.2f}" for k, v in terms_total.items()))
    print("  ends: " + str(dict(collections.Counter(r["reason"] for r in rows))))


if __name__ == "__main__":
    main()
