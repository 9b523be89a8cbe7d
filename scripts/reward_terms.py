"""Probe (issue 11): each reward term's mean size per step for standing, a gait and random
actions (and a trained policy), on each dynamics profile.

    .venv/bin/python scripts/reward_terms.py [--profiles geared mathworks] [--episodes 3] \
        [--gait docs/results/gaits/mathworks.json] [--set joint_accel_unit_rad_s2=300] \
        [--reward reshaped|standard|standard_10joint] [--policy docs/results/policies/POLICY.pt]

Policies: ``zero`` sends no torque; ``stand`` holds the start crouch with joint PD (1 N m/rad,
as tests/env does); ``gait`` is the scripted gait of gustwind.sanity (or an optimised gait
file, --gait); ``random`` draws uniform actions in [-1, 1]; each ``--policy FILE`` (repeatable)
adds a row named after the file. Prints, per profile and policy, the mean steps survived, the
mean distance walked, each term's mean per step (weighted, as it enters the reward) and the
mean return, as a markdown table.
"""
from __future__ import annotations

import argparse

import numpy as np

from gustwind import info_keys as K
from gustwind.rollout import run_episode
from gustwind.config import REWARD_NAMES, add_wind_level_option, parse_settings
from gustwind.env import OBS_FIELDS, GustyBipedEnv
from gustwind.sanity import GaitConfig, ScriptedGait


def _policies(env, gait_config, rng, policy_files=()):
    nominal, max_torque = env.nominal_joint_angles_rad, env.config.actuator.max_torque_nm

    def stand(obs):
        q = obs[OBS_FIELDS["joint_angles_rad"]]
        return np.clip(1.0 * (nominal - q) / max_torque, -1, 1).astype(np.float32)

    gait = ScriptedGait(nominal, max_torque, gait_config)
    # run_episode calls the gait's reset() at each episode start.
    policies = {
        "zero": lambda obs: np.zeros(10, np.float32),
        "stand": stand,
        "gait": gait,
        "random": lambda obs: rng.uniform(-1, 1, 10).astype(np.float32),
    }
    if policy_files:
        import os

        from gustrun.evaluate import load_policy_file

        for path in policy_files:
            policies[os.path.splitext(os.path.basename(path))[0]] = load_policy_file(path)[0]
    return policies


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--profiles", nargs="+", default=["geared", "mathworks"])
    ap.add_argument("--episodes", type=int, default=3)
    add_wind_level_option(ap)
    ap.add_argument("--gait", help="an optimised gait file (gustwind.gaits) for the gait row")
    ap.add_argument("--set", action="append", default=[], metavar="NAME=VALUE")
    ap.add_argument("--reward", choices=REWARD_NAMES, default="reshaped")
    ap.add_argument("--policy", action="append", default=[],
                    help="an exported policy file (gustwind export) for a row; repeatable")
    args = ap.parse_args(argv)
    overrides = parse_settings(args.set)
    gait_config = GaitConfig()
    if args.gait:
        from gustwind.gaits import load

        gait_config = load(args.gait)[0]
    rows = []
    for profile in args.profiles:
        env = GustyBipedEnv(wind_level=args.wind_level, profile=profile, reward=args.reward, **overrides)
        rng = np.random.default_rng(0)
        for name, policy in _policies(env, gait_config, rng, args.policy).items():
            terms, steps, returns, distance = {}, 0, [], 0.0
            for ep in range(args.episodes):
                episode = run_episode(env, policy, seed=ep)
                steps += episode.steps
                for key, value in episode.reward_terms.items():
                    terms[key] = terms.get(key, 0.0) + value
                returns.append(episode.total_return)
                distance += float(episode.info.get(K.DISTANCE_M, 0.0))
            rows.append((profile, name, steps / args.episodes, distance / args.episodes,
                         {k: v / steps for k, v in terms.items()}, float(np.mean(returns))))
        env.close()
    names = list(dict.fromkeys(n for row in rows for n in row[4]))
    print("| profile | policy | steps survived | distance m | " + " | ".join(names) + " | return |")
    print("|" + " --- |" * (len(names) + 5))
    for profile, name, steps, distance, terms, ret in rows:
        print(f"| {profile} | {name} | {steps:.0f} | {distance:.2f} | "
              + " | ".join(f"{terms.get(n, 0.0):+.4f}" for n in names) + f" | {ret:.2f} |")


if __name__ == "__main__":
    main()
