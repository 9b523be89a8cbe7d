"""Pendulum-v1 learning curve of algos.ddpg: deterministic evaluation return at checkpoints.

    .venv/bin/python benchmarks/ddpg_pendulum.py --seed 0 --steps 20000 [--set KEY=VALUE ...]

Prints the mean return of 10 evaluation episodes (explore=False: no OU noise) before
training and after each 2k env steps, with the settings used (make_config defaults unless
--set). One local env runner, one learner, torch threads = --threads.
"""
from __future__ import annotations

import argparse
import json
import time


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--steps", type=int, default=20_000)
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--eval-episodes", type=int, default=10)
    p.add_argument("--set", action="append", default=[], help="make_config setting KEY=JSON")
    args = p.parse_args()

    import ray
    import torch

    torch.set_num_threads(args.threads)
    ray.init(address="local", num_cpus=2, include_dashboard=False, log_to_driver=False)
    from algos.ddpg import make_config

    settings = {}
    for kv in args.set:
        k, v = kv.split("=", 1)
        settings[k] = json.loads(v)
    config = (
        make_config(**settings)
        .environment("Pendulum-v1")
        .env_runners(num_env_runners=0)
        .evaluation(evaluation_num_env_runners=0, evaluation_duration=args.eval_episodes,
                    evaluation_duration_unit="episodes")
        .debugging(seed=args.seed)
    )
    algo = config.build_algo()
    print(json.dumps({"seed": args.seed, "threads": args.threads, "settings": settings}), flush=True)

    def evaluate() -> float:
        return algo.evaluate()["env_runners"]["episode_return_mean"]

    print(f"steps=0 eval_return={evaluate():.1f}", flush=True)
    t0, steps, next_report = time.time(), 0, 2000
    while steps < args.steps:
        steps = int(algo.train()["env_runners"]["num_env_steps_sampled_lifetime"])
        if steps >= next_report or steps >= args.steps:
            print(f"steps={steps} eval_return={evaluate():.1f} wall_s={time.time() - t0:.0f}", flush=True)
            next_report += 2000
    algo.stop()
    ray.shutdown()


if __name__ == "__main__":
    main()
