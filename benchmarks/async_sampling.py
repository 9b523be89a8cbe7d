"""One trial on two cores: DDPG with async sampling against the same DDPG on one core.

Issue 12 item 4. Both runs are the walking recipe's DDPG (variant D's networks and TD3's
switches, batch 100, one update per env step, Gaussian noise, a uniform random warm-up) on
the biped at wind level 3, built in this one process and timed one after the other, in
--rounds alternating blocks so that a change of load on the machine hits both alike:

  (a) sync, 1 core:  `num_env_runners: 0`; the driver samples, then updates (torch 1 thread);
  (b) async, 2 cores: `async_sampling: true, num_env_runners: 1`; a remote env runner
      samples the next fragment while the driver updates on the last one.

Each run first warms up past `num_steps_sampled_before_learning_starts`, then each timed
block is `--block-steps` env steps of `algo.train()`. Printed per run: env steps/s, the
update-to-data ratio that ran (`train/updates_per_env_step`: it must be the same in both)
and (b)'s policy lag. From (a)'s own timers the script prints the ideal speed-up of
overlapping sampling with updating, (t_env + t_update) / max(t_env, t_update), and as a
control the cores that two plain busy-loop processes get together right then (the ceiling
on a shared machine).

    .venv/bin/python benchmarks/async_sampling.py            # minutes: 2 x 3 timed blocks
    .venv/bin/python benchmarks/async_sampling.py --json     # also one JSON line

The last lines are `ratio async/sync env steps/s: R`, `ideal: I`, `cores available: C`.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from sampling_scaling import cores_available  # noqa: E402
from gustwind.config import add_wind_level_option  # noqa: E402

#: The walking recipe (experiments/compare_walking.yaml's DDPG settings).
RECIPE = dict(
    train_batch_size=100, exploration_noise="gaussian", gaussian_sigma=0.1, gamma=0.98,
    actor_lr=7e-4, critic_lr=7e-4, actor_weight_decay=0.0, critic_weight_decay=0.0,
    grad_clip=None, twin_q=True, target_policy_noise=0.2, target_noise_clip=0.5,
    policy_delay=2, critic_layout="concat", random_warmup=True, her_bonus=0.1,
)


def _parse(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    add_wind_level_option(p)
    p.add_argument("--warmup-steps", type=int, default=1000,
                   help="num_steps_sampled_before_learning_starts (untimed)")
    p.add_argument("--block-steps", type=int, default=2000, help="env steps per timed block")
    p.add_argument("--rounds", type=int, default=3, help="timed blocks per run, alternating")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--json", action="store_true")
    return p.parse_args(argv)


def _build(args, asynchronous: bool):
    from ray.tune.registry import register_env

    from algos.ddpg import make_config

    def make_biped(env_config):
        import gustwind

        return gustwind.GustyBipedEnv(**env_config)

    register_env("gustwind_biped_async_bench", make_biped)
    config = make_config(**RECIPE, async_sampling=asynchronous,
                         num_steps_sampled_before_learning_starts=args.warmup_steps)
    config.environment("gustwind_biped_async_bench",
                       env_config={"wind_level": args.wind_level, "reward": "reshaped"})
    config.env_runners(num_env_runners=1 if asynchronous else 0, num_cpus_per_env_runner=1)
    config.reporting(min_sample_timesteps_per_iteration=args.block_steps,
                     min_time_s_per_iteration=0)
    config.debugging(seed=args.seed)
    algo = config.build_algo()
    while _sampled(algo.train()) < args.warmup_steps + 200:  # past the warm-up
        pass
    return algo


def _sampled(result) -> int:
    return int(result["env_runners"]["num_env_steps_sampled_lifetime"])


def _block(algo) -> dict:
    """One timed train() call (min_sample_timesteps_per_iteration makes it one block)."""
    t0 = time.perf_counter()
    result = algo.train()
    elapsed = time.perf_counter() - t0
    return {"steps": int(result["env_runners"]["num_env_steps_sampled"]), "seconds": elapsed,
            "result": result, "timers": result.get("timers", {})}


def main(argv=None) -> int:
    args = _parse(argv)
    import ray
    import torch

    torch.set_num_threads(1)
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        runs = {"sync": _build(args, False), "async": _build(args, True)}
        totals = {k: [0, 0.0] for k in runs}
        last = {}
        for _ in range(args.rounds):
            for name, algo in runs.items():
                b = _block(algo)
                totals[name][0] += b["steps"]
                totals[name][1] += b["seconds"]
                last[name] = b
        cores = cores_available(2)
    finally:
        for algo in locals().get("runs", {}).values():
            algo.stop()
        ray.shutdown()

    rate = {k: s / t for k, (s, t) in totals.items()}
    out = {"wind_level": args.wind_level, "block_steps": args.block_steps, "rounds": args.rounds}
    for name in runs:
        off = last[name]["result"].get("off_policy", {})
        out[name] = {"env_steps_per_s": rate[name],
                     "updates_per_env_step": off.get("updates_per_env_step"),
                     "policy_lag_updates_mean": off.get("policy_lag_updates_mean"),
                     "policy_lag_updates_max": off.get("policy_lag_updates_max")}
        print(f"{name:5s}: {rate[name]:6.1f} env steps/s  updates/env step "
              f"{off.get('updates_per_env_step', float('nan')):.3f}  policy lag mean "
              f"{off.get('policy_lag_updates_mean', 0.0):.1f} max "
              f"{off.get('policy_lag_updates_max', 0.0):.0f} updates")
    # The ideal overlap from the sync run's own timers (per training step, mean).
    timers = last["sync"]["timers"]
    t_env = float(timers.get("env_runner_sampling_timer", float("nan")))
    t_update = (float(timers.get("learner_update_timer", float("nan")))
                + float(timers.get("replay_buffer_sampling_timer", 0.0))
                + float(timers.get("replay_buffer_add_data_timer", 0.0)))
    ideal = (t_env + t_update) / max(t_env, t_update)
    out.update(ratio=rate["async"] / rate["sync"], ideal=ideal, t_env_s=t_env,
               t_update_s=t_update, cores_available=cores)
    print(f"sync run per training step: sampling {1e3 * t_env:.1f} ms, updating {1e3 * t_update:.1f} ms")
    print(f"ratio async/sync env steps/s: {out['ratio']:.2f}")
    print(f"ideal: {ideal:.2f}")
    print(f"cores available: {cores:.2f}")
    if args.json:
        print(json.dumps(out, default=float))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
