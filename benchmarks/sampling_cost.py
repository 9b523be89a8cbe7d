"""An experiment's sampling cost per env step, by envs per env runner (not a test).

Builds the first trial of an experiment file as its trials build it (`build_rllib_config`),
with the driver's own env runner sampling (no remote runners, no learner updates), and times
`EnvRunner.sample()` with the policy acting and with uniform random actions, for each
`--envs` count of vectorised envs in the runner. What it tells: how much of a training env
step RLlib's connectors and the policy's forward pass cost beside the env itself, and how
much of that a vectorised runner shares out (issue 27: `docs/crossq.md`).

    .venv/bin/python benchmarks/sampling_cost.py --file experiments/fast_walk.yaml --envs 1 2 4

Prints one line per count: ms per env step with the policy and with uniform actions (best of
`--repeats` blocks of `--steps` env steps).
"""
from __future__ import annotations

import argparse
import time


def _parse(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--file", default="experiments/fast_walk.yaml", help="experiment file")
    p.add_argument("--envs", type=int, nargs="+", default=[1, 2, 4],
                   help="envs per env runner to measure")
    p.add_argument("--steps", type=int, default=1000, help="env steps per timed block")
    p.add_argument("--repeats", type=int, default=2)
    return p.parse_args(argv)


def _ms_per_step(runner, steps: int, repeats: int) -> float:
    best = float("inf")
    for _ in range(repeats):
        t = time.perf_counter()
        runner.sample(num_timesteps=steps)
        best = min(best, time.perf_counter() - t)
    return 1e3 * best / steps


def main(argv=None) -> None:
    args = _parse(argv)
    import ray
    import torch

    from algos.console import quiet_known_notices
    from algos.exploration import set_uniform_actions
    from gustrun.rllib_config import build_rllib_config
    from gustrun.schema.load import load_experiment

    torch.set_num_threads(1)
    quiet_known_notices()
    spec = load_experiment(args.file).trials()[0].spec()
    ray.init(num_cpus=1, include_dashboard=False, log_to_driver=False)
    print(f"sampling cost | {args.file} | {spec.algorithm} | 1 torch thread | "
          f"best of {args.repeats} x {args.steps} env steps", flush=True)
    for n in args.envs:
        config = build_rllib_config(spec)
        config.env_runners(num_env_runners=0, num_envs_per_env_runner=n)
        if getattr(config, "async_sampling", False):
            config.async_sampling = False  # the driver's runner samples here
        algo = config.build_algo()
        try:
            runner = algo.env_runner
            set_uniform_actions(runner, False)
            runner.sample(num_timesteps=200)  # warm up
            policy = _ms_per_step(runner, args.steps, args.repeats)
            set_uniform_actions(runner, True)
            uniform = _ms_per_step(runner, args.steps, args.repeats)
        finally:
            algo.stop()
        print(f"envs per runner {n}: policy {policy:.2f} ms per env step, "
              f"uniform actions {uniform:.2f}", flush=True)
    ray.shutdown()


if __name__ == "__main__":
    main()
