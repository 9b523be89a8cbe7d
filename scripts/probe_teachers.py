"""Which committed policy walks each wind cell, as it is or mirrored (issue 26 item 3).

A probe of the teachers a policy for every wind could be distilled from: each policy file
given runs the goal's test (10 seeded deterministic episodes a cell from seed 40000, the
robustness map's cells) at the cells asked for, and, with ``--mirror``, as its mirror image
(gustwind.symmetry: the observation mirrored in, the action mirrored out), which walks the
mirrored wind (a crosswind to the left becomes one to the right; head and tail wind stay
themselves).

    .venv/bin/python scripts/probe_teachers.py POLICY.pt [--mirror] --cells 4:to_right 5:head \
        [--episodes 10] [--seed 40000]

Prints one line a cell: walked / survived of the episodes, the mean distance in 10 s.
"""
from __future__ import annotations

import argparse
import json


def main() -> None:
    from gustrun.distill import teacher_policy
    from gustrun.evaluate import load_any_policy
    from gustrun.schema import TrialEnvSpec
    from gustwind.rollout import evaluate_policy
    from gustwind.wind import WIND_DIRECTIONS

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("policy")
    p.add_argument("--mirror", action="store_true", help="run the policy's mirror image")
    p.add_argument("--cells", nargs="+", required=True, help="LEVEL:DIRECTION, e.g. 5:head")
    p.add_argument("--episodes", type=int, default=10)
    p.add_argument("--seed", type=int, default=40_000)
    a = p.parse_args()
    policy, spec = teacher_policy(a.policy, a.mirror), load_any_policy(a.policy)[1]
    env_kwargs = TrialEnvSpec.of_stored(spec).test_env_kwargs()
    for cell in a.cells:
        level, direction = cell.split(":")
        summary = evaluate_policy(policy, {**env_kwargs, **WIND_DIRECTIONS[direction]},
                                  wind_level=int(level), episodes=a.episodes, seed=a.seed)
        v = summary.verdict()
        print(json.dumps({"policy": a.policy, "mirror": a.mirror, "level": int(level),
                          "direction": direction,
                          "walked": round(v["walked_fraction"] * a.episodes),
                          "survived": round(v["survived_fraction"] * a.episodes),
                          "episodes": a.episodes,
                          "distance_m": round(v["distance_m_mean"], 2)}), flush=True)


if __name__ == "__main__":
    main()
