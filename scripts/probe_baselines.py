"""Probe (issue 7 step 1): random-policy and zero-action baselines of the biped at a wind level.

Prints, per policy, the episode length, return (with each reward term's share), termination
reasons, distance, flight fraction and alternating steps, over N seeded episodes.
  nice -n 19 .venv/bin/python scripts/probe_baselines.py --wind-level 3 --episodes 20
"""
from __future__ import annotations

import argparse
import collections

import numpy as np

import gustwind
from gustwind import info_keys as K
from gustwind.rollout import run_episode
from gustwind.config import add_wind_level_option


def run(env, policy, episodes, seed):
    rows = []
    for i in range(episodes):
        episode = run_episode(env, policy, seed=seed + i)
        info = episode.info
        rows.append(dict(steps=episode.steps, ret=episode.total_return,
                         terms=collections.Counter(episode.reward_terms),
                         reason=info[K.TERMINATION_REASON],
                         dist=info[K.DISTANCE_M], flight=info[K.EPISODE_FLIGHT_FRACTION],
                         alt=info[K.EPISODE_ALTERNATING_STEPS]))
    return rows


def summary(name, rows):
    steps = np.array([r["steps"] for r in rows]); ret = np.array([r["ret"] for r in rows])
    reasons = collections.Counter(r["reason"] for r in rows)
    terms = collections.Counter()
    for r in rows:
        terms.update(r["terms"])
    print(f"{name}: episodes {len(rows)}  steps mean {steps.mean():.1f} (min {steps.min()}, "
          f"max {steps.max()})  return mean {ret.mean():.3f} (sd {ret.std():.3f}, max {ret.max():.3f})")
    print("   terms (mean per episode): " + ", ".join(
        f"{k} {v / len(rows):+.3f}" for k, v in terms.items()))
    print(f"   reasons {dict(reasons)}  distance mean {np.mean([r['dist'] for r in rows]):+.3f} m"
          f"  flight {np.mean([r['flight'] for r in rows]):.3f}  alt steps "
          f"{np.mean([r['alt'] for r in rows]):.2f}")


def main():
    ap = argparse.ArgumentParser()
    add_wind_level_option(ap)
    ap.add_argument("--episodes", type=int, default=20)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--reward", default="reshaped")
    args = ap.parse_args()
    env = gustwind.GustyBipedEnv(wind_level=args.wind_level, reward=args.reward)
    rng = np.random.default_rng(args.seed)
    zero = np.zeros(10, np.float32)
    summary("zero action", run(env, lambda o: zero, args.episodes, args.seed))
    summary("uniform random [-1,1]", run(env, lambda o: rng.uniform(-1, 1, 10).astype(np.float32),
                                         args.episodes, args.seed))
    summary("gaussian sigma 0.3", run(env, lambda o: np.clip(rng.normal(0, 0.3, 10), -1, 1)
                                      .astype(np.float32), args.episodes, args.seed))
    # OU noise like DDPG's initial exploration (theta 1, sigma 0.1, dt 0.025) around 0
    state = {"x": np.zeros(10)}
    def ou(o):
        x = state["x"]
        x += 1.0 * (0 - x) * 0.025 + 0.1 * np.sqrt(0.025) * rng.standard_normal(10)
        return np.clip(x, -1, 1).astype(np.float32)
    summary("OU noise (theta 1, sigma 0.1)", run(env, ou, args.episodes, args.seed))
    # References that do not fall: a PD hold of the initial crouch, and the env helper's
    # scripted stepping gait (gustwind.sanity, no learning).
    from gustwind.sanity import ScriptedGait, GaitConfig
    nominal, tmax = env.nominal_joint_angles_rad, env.config.actuator.max_torque_nm
    def stand(o):
        q = o[11:21]
        return np.clip(1.5 * (nominal - q) / tmax, -1, 1).astype(np.float32)
    summary("PD stand (1.5 N m/rad to the initial crouch)", run(env, stand, args.episodes, args.seed))
    gait = ScriptedGait(nominal, tmax, GaitConfig())
    rows = []
    for i in range(args.episodes):
        gait.reset()  # the gait is open-loop in time: restart its clock each episode
        rows += run(env, gait, 1, args.seed + i)
    summary("scripted stepping gait (gustwind.sanity)", rows)


if __name__ == "__main__":
    main()
