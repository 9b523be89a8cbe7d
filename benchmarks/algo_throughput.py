"""Training throughput (env steps/s) of SAC and A3C beside DDPG's, same env, one run.

    flock /tmp/gustwind-heavy.lock .venv/bin/python benchmarks/algo_throughput.py \
        [--env biped|pendulum] [--steps 1000] [--algos ddpg,sac,sac-rllib,a3c] [--threads 1]

Each algorithm (``sac`` = the default flat-replay SAC, ``sac-rllib`` = SAC on RLlib's own
episode buffers) runs Algorithm.train() on the same env in this one process's local Ray
(2 CPUs), one after the other, with its make_config defaults (the paper's 400-300 nets,
batch 256, 1 gradient update per env step for DDPG and SAC; A3C: one update per 20-step
fragment) except the warm-up, set to the same ``--warmup`` env steps for DDPG and SAC.
Untimed: building the algorithm, the warm-up, one first iteration past it. Timed: whole
iterations until ``--steps`` more env steps were sampled. env steps/s = sampled steps /
wall time of those iterations; the ratio column is against DDPG's figure.

Layouts (what each algorithm is built for, on a 2-core machine): DDPG and SAC sample on
the driver's own env runner (num_env_runners=0) and learn in the driver; A3C samples on
2 remote env runners asynchronously while the driver learns (its point), so it uses both
cores. Printed with the results.
"""
from __future__ import annotations

import argparse
import json
import platform
import time

from gustwind.config import add_wind_level_option


def _env(name: str, wind_level: int):
    from ray import tune

    if name == "pendulum":
        return "Pendulum-v1"

    def make_biped(env_config):
        from gustwind import GustyBipedEnv

        return GustyBipedEnv(**env_config)

    tune.register_env("gustwind_bench_biped", make_biped)
    return "gustwind_bench_biped"


def _config(algo: str, env: str, env_config: dict, warmup: int, seed: int):
    if algo == "ddpg":
        from algos.ddpg import make_config

        config = make_config(num_steps_sampled_before_learning_starts=warmup)
        config.env_runners(num_env_runners=0)
    elif algo in ("sac", "sac-rllib"):
        from algos.sac import make_config

        # "sac": flat replay (DDPG's buffer) feeding RLlib's SAC learner, the default;
        # "sac-rllib": RLlib's own episode replay buffer path.
        config = make_config(
            num_steps_sampled_before_learning_starts=warmup, flat_replay=(algo == "sac")
        )
        config.env_runners(num_env_runners=0)
    elif algo == "a3c":
        from algos.a3c import make_config

        config = make_config()
        config.env_runners(num_env_runners=2, num_cpus_per_env_runner=0.5)
    else:
        raise ValueError(
            f"--algos: unknown algorithm {algo!r}; choose ddpg, sac, sac-rllib, a3c"
        )
    return config.environment(env, env_config=env_config).debugging(seed=seed)


def _updates(result: dict) -> float:
    learners = result.get("learners", {})
    a3c = result.get("a3c")
    if a3c is not None:
        return float(a3c.get("weights_version", 0))
    allm = learners.get("__all_modules__", {})
    for key in ("num_updates_lifetime", "num_env_steps_trained_lifetime"):
        if key in allm:
            return float(allm[key]) / (256.0 if key == "num_env_steps_trained_lifetime" else 1.0)
    return float("nan")


def measure(algo: str, env: str, env_config: dict, steps: int, warmup: int, seed: int) -> dict:
    config = _config(algo, env, env_config, warmup, seed)
    t_build = time.perf_counter()
    algorithm = config.build_algo()
    build_s = time.perf_counter() - t_build
    try:
        result = algorithm.train()
        while result["env_runners"]["num_env_steps_sampled_lifetime"] <= warmup:
            result = algorithm.train()
        result = algorithm.train()  # one full iteration with updates, untimed
        steps0 = result["env_runners"]["num_env_steps_sampled_lifetime"]
        updates0 = _updates(result)
        t0 = time.perf_counter()
        while result["env_runners"]["num_env_steps_sampled_lifetime"] - steps0 < steps:
            result = algorithm.train()
        wall = time.perf_counter() - t0
        sampled = result["env_runners"]["num_env_steps_sampled_lifetime"] - steps0
        updates = _updates(result) - updates0
        extra = {}
        if "a3c" in result:
            extra = {k: result["a3c"][k] for k in ("policy_lag_updates_mean", "policy_lag_updates_max")}
    finally:
        algorithm.stop()
    return {
        "algo": algo,
        "env_steps": int(sampled),
        "seconds": round(wall, 2),
        "env_steps_per_s": sampled / wall,
        "updates": int(updates),
        "updates_per_s": updates / wall,
        "build_s": round(build_s, 1),
        "num_env_runners": config.num_env_runners,
        **{k: float(v) for k, v in extra.items()},
    }


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--env", choices=["biped", "pendulum"], default="biped")
    add_wind_level_option(p, help="biped only: Beaufort level")
    p.add_argument("--steps", type=int, default=1000, help="timed env steps per algorithm")
    p.add_argument("--warmup", type=int, default=1000, help="DDPG/SAC learning-starts steps")
    p.add_argument("--algos", default="ddpg,sac,sac-rllib,a3c")
    p.add_argument("--threads", type=int, default=1, help="torch.set_num_threads (driver)")
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args()

    import ray
    import torch

    torch.set_num_threads(args.threads)
    ray.init(address="local", num_cpus=2, include_dashboard=False, log_to_driver=False)
    env = _env(args.env, args.wind_level)
    env_config = {"wind_level": args.wind_level} if args.env == "biped" else {}
    rows = []
    for algo in [a.strip() for a in args.algos.split(",") if a.strip()]:
        row = measure(algo, env, env_config, args.steps, args.warmup, args.seed)
        rows.append(row)
        print(json.dumps(row), flush=True)
    ray.shutdown()

    print(f"\nenv={args.env} (wind level {args.wind_level if args.env == 'biped' else '-'}), "
          f"torch threads {args.threads}, {platform.processor() or platform.machine()}, "
          f"timed {args.steps} env steps each")
    base = next((r["env_steps_per_s"] for r in rows if r["algo"] == "ddpg"), None)
    print(f"{'algo':9} {'runners':>7} {'env steps/s':>12} {'updates/s':>10} {'vs DDPG':>8}")
    for r in rows:
        ratio = f"{r['env_steps_per_s'] / base:8.2f}" if base else "       -"
        print(f"{r['algo']:9} {r['num_env_runners']:7d} {r['env_steps_per_s']:12.1f} "
              f"{r['updates_per_s']:10.1f} {ratio}")


if __name__ == "__main__":
    main()
