"""Sampling throughput (env steps/s) against the number of RLlib env runners.

Each env runner is a Ray actor with one CPU stepping its own biped env(s) with the
algorithm's exploration (the DDPG RLModule plus its OU-noise connector by default), exactly
as in training, but with no learner updates, so the figure is the sampling side alone.
For each runner count N (1, 2, 4, ... up to --max-runners) the script builds a fresh
EnvRunnerGroup, warms it up, then times rounds in which all N runners sample
--steps-per-runner steps in parallel, and prints env steps/s and the ratio to N = 1.
Ideal scaling is ratio = N while N <= free cores; this machine has 2 cores. The 1-minute
load average is printed with each row: with other work on the machine, more runners also
win a larger share of the cores, so read the ratios together with it. Steps per
CPU-second (the runners' own process CPU time) is printed too: if it stays flat as N grows,
sampling itself has no per-runner overhead and throughput scales with the cores it gets.
As a control, N plain busy-loop processes are run right after each row: the cores they get
together are the ceiling any speed-up could reach on the machine at that moment.

    flock /tmp/gustwind-heavy.lock .venv/bin/python benchmarks/sampling_scaling.py
    flock /tmp/gustwind-heavy.lock .venv/bin/python benchmarks/sampling_scaling.py --env Pendulum-v1 --algo ppo

On a cluster, run it on the head (e.g. `ray submit cluster/aws.yaml
benchmarks/sampling_scaling.py -- --address auto --runners 1,8,32`).
"""

from __future__ import annotations

import argparse
import json
import os
import time

from gustwind.config import add_wind_level_option

BIPED = "gustwind/GustyBiped-v0"


def _parse() -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--env", default=BIPED, help="Gymnasium id (default: the biped)")
    add_wind_level_option(p, help="biped only: Beaufort level")
    p.add_argument("--algo", default="ddpg", choices=["ddpg", "sac", "ppo"], help="whose RLModule/exploration samples")
    p.add_argument("--runners", default="1,2,4", help="comma-separated env runner counts")
    p.add_argument("--max-runners", type=int, default=None, help="stop at this many runners")
    p.add_argument("--envs-per-runner", type=int, default=1, help="num_envs_per_env_runner")
    p.add_argument("--steps-per-runner", type=int, default=400, help="env steps each runner samples per round")
    p.add_argument("--rounds", type=int, default=3, help="timed rounds per runner count")
    p.add_argument("--address", default="local", help="Ray address ('local': an isolated Ray on this machine)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--json", action="store_true", help="also print the results as one JSON line")
    return p.parse_args()


def _burn(seconds: float, out) -> None:
    t0, c0 = time.perf_counter(), time.process_time()
    while time.perf_counter() - t0 < seconds:
        pass
    out.put(time.process_time() - c0)


def cores_available(processes: int, seconds: float = 2.0) -> float:
    """Cores that `processes` plain busy-loop processes get together right now (the control:
    on a machine shared with other work, the ceiling any sampling speed-up can reach)."""
    import multiprocessing as mp

    out = mp.Queue()
    procs = [mp.Process(target=_burn, args=(seconds, out)) for _ in range(processes)]
    t0 = time.perf_counter()
    for p in procs:
        p.start()
    cpu = sum(out.get() for _ in procs)
    for p in procs:
        p.join()
    return cpu / (time.perf_counter() - t0)


def _config(args, num_runners: int):
    from ray.tune.registry import register_env

    env_name = args.env
    if args.env == BIPED:
        def make_biped(env_config):
            import gustwind

            return gustwind.GustyBipedEnv(**env_config)

        env_name = "gustwind_biped_bench"
        register_env(env_name, make_biped)
    if args.algo == "ppo":
        from ray.rllib.algorithms.ppo import PPOConfig

        config = PPOConfig()
    else:
        from algos.registry import build_algorithm_config

        config = build_algorithm_config(args.algo)
    env_config = {"wind_level": args.wind_level} if args.env == BIPED else {}
    config.environment(env_name, env_config=env_config)
    config.env_runners(
        num_env_runners=num_runners,
        num_envs_per_env_runner=args.envs_per_runner,
        num_cpus_per_env_runner=1,
    )
    config.debugging(seed=args.seed)
    return config


def measure(args, num_runners: int) -> dict:
    from ray.rllib.env.env_runner_group import EnvRunnerGroup

    config = _config(args, num_runners)
    group = EnvRunnerGroup(config=config, local_env_runner=False, num_env_runners=num_runners)
    steps = args.steps_per_runner

    def sample(runner):
        # CPU time of the runner's process too: with other work on the machine, wall-clock
        # throughput measures the share of the cores the runners got, CPU time the cost.
        cpu0 = time.process_time()
        episodes = runner.sample(num_timesteps=steps, explore=True)
        return sum(len(e) for e in episodes), time.process_time() - cpu0

    try:
        group.foreach_env_runner(sample, local_env_runner=False)  # warm-up: imports, first resets
        times, counts, cpu = [], [], []
        for _ in range(args.rounds):
            t0 = time.perf_counter()
            per_runner = group.foreach_env_runner(sample, local_env_runner=False)
            times.append(time.perf_counter() - t0)
            counts.append(sum(n for n, _ in per_runner))
            cpu.append(sum(c for _, c in per_runner))
    finally:
        group.stop()
    return {
        "env_runners": num_runners,
        "env_steps": sum(counts),
        "seconds": sum(times),
        "steps_per_s": sum(counts) / sum(times),
        "steps_per_cpu_s": sum(counts) / max(sum(cpu), 1e-9),
        # Other processes on the machine take cores too; the 1-minute load says how many.
        "load_avg_1min": os.getloadavg()[0],
    }


def main() -> None:
    args = _parse()
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    import ray

    counts = [int(x) for x in args.runners.split(",")]
    if args.max_runners:
        counts = sorted({c for c in counts if c <= args.max_runners} | {args.max_runners})
    if args.address == "local":
        ray.init(address="local", num_cpus=max(counts), include_dashboard=False,
                 object_store_memory=200 * 1024**2, log_to_driver=False)
    else:
        ray.init(address=args.address, log_to_driver=False)
    cores = os.cpu_count()
    print(f"sampling throughput: env={args.env} algo={args.algo} envs/runner={args.envs_per_runner} "
          f"steps/runner/round={args.steps_per_runner} rounds={args.rounds} cores on this machine={cores}")
    results = []
    try:
        for n in counts:
            r = measure(args, n)
            r["control_cores"] = cores_available(n)
            results.append(r)
            base = results[0]["steps_per_s"]
            print(f"  {n:3d} env runners: {r['steps_per_s']:8.1f} env steps/s "
                  f"({r['env_steps']} steps in {r['seconds']:.1f} s)  ratio to 1 runner: {r['steps_per_s'] / base:.2f}x "
                  f"(ideal {min(n, cores) / min(counts[0], cores):.0f}x)  "
                  f"{r['steps_per_cpu_s']:.1f} steps per CPU-second "
                  f"({r['steps_per_cpu_s'] / results[0]['steps_per_cpu_s']:.2f}x of 1 runner's)  "
                  f"load avg {r['load_avg_1min']:.1f}; control: {n} busy processes got "
                  f"{r['control_cores']:.2f} cores", flush=True)
    finally:
        ray.shutdown()
    if len(results) > 1:
        print(f"scaling ratio {results[-1]['env_runners']} vs {results[0]['env_runners']} runners: "
              f"{results[-1]['steps_per_s'] / results[0]['steps_per_s']:.2f}x")
    if args.json:
        print(json.dumps(results))


if __name__ == "__main__":
    main()
