"""Training throughput against Stable-Baselines3, side by side in one process (not a test).

    nice -n 19 .venv/bin/python benchmarks/peer_throughput.py [--batches 64 256] \
        [--warmup 600] [--steps 1500] [--repeats 1] [--algos ddpg td3 sac crossq] \
        [--profile geared] [--crossq-critic-hiddens 1024 1024]

Needs the ``bench`` extra (stable-baselines3, sb3-contrib). Every row trains on GustyBiped at wind level
3 (reshaped reward, the chosen ``--profile``) with 400-300 nets, one gradient update per
env step, the same batch size, after ``--warmup`` env steps, and times ``--steps`` more env
steps (env steps / wall seconds, one torch thread):

- ``sb3 ddpg`` / ``gustwind ddpg``: OU noise (theta 1, sigma 0.1, dt 0.025, MathWorks');
- ``sb3 td3`` / ``gustwind td3``: the same plus twin critics, target smoothing 0.2 / 0.5,
  policy delay 2 (gustwind: ``twin_q``, ``target_policy_noise``, ``policy_delay``);
- ``sb3 sac`` / ``gustwind sac``: SAC with automatic entropy tuning;
- ``sb3 crossq`` / ``gustwind crossq``: sb3-contrib's CrossQ against ours (algos.crossq),
  both at their defaults (batch renorm in actor and critics, no target networks, Adam betas
  0.5/0.999, policy delay 3, a uniform warm-up) with 400-300 actor and critics, or the
  critics ``--crossq-critic-hiddens`` gives (sb3-contrib's default is 1024 1024).

gustwind rows run ``Algorithm.train()`` through RLlib with the sampling env runner in the
driver (``num_env_runners=0``): sampling, connectors, the flat replay buffer, the learner
update and weight sync, i.e. the bare algorithm without Tune, MLflow or checkpoints (for
those see ``benchmarks/trial_overhead.py``). After each batch size it prints
``ratio gustwind/sb3 <algo> batch=B: R``. With ``--repeats N`` each pair of rows is measured
N times, alternating the libraries (sb3, gustwind, sb3, gustwind, ...), so a change in the
machine's load falls on both; R is then the ratio of the median rates, printed beside the
range of the N paired ratios (a single run's ratio moves between runs: docs/algorithms.md).
"""
from __future__ import annotations

import argparse
import platform
import time

import numpy as np

from gustwind.config import DEFAULT_WIND_LEVEL

OU = dict(theta=1.0, sigma=0.1, dt=0.025)


def _env_kwargs(profile: str) -> dict:
    return {"wind_level": DEFAULT_WIND_LEVEL, "reward": "reshaped", "profile": profile}


# ------------------------------------------------------------------------------ SB3
def sb3_rate(algo: str, batch: int, warmup: int, steps: int, seed: int, profile: str,
             crossq_critic=None) -> float:
    from stable_baselines3 import DDPG, SAC, TD3
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.noise import OrnsteinUhlenbeckActionNoise

    from gustwind.env import GustyBipedEnv

    env = GustyBipedEnv(**_env_kwargs(profile))
    n = env.action_space.shape[0]
    common = dict(learning_starts=warmup, batch_size=batch, train_freq=1, gradient_steps=1,
                  policy_kwargs={"net_arch": [400, 300]}, seed=seed, verbose=0, device="cpu",
                  buffer_size=200_000)
    if algo == "sac":
        model = SAC("MlpPolicy", env, **common)
    elif algo == "crossq":
        from sb3_contrib import CrossQ

        net = {"pi": [400, 300], "qf": list(crossq_critic or [400, 300])}
        model = CrossQ("MlpPolicy", env, **{**common, "policy_kwargs": {"net_arch": net}})
    else:
        noise = OrnsteinUhlenbeckActionNoise(np.zeros(n), OU["sigma"] * np.ones(n),
                                             theta=OU["theta"], dt=OU["dt"])
        cls = DDPG if algo == "ddpg" else TD3
        model = cls("MlpPolicy", env, action_noise=noise, **common)

    class Clock(BaseCallback):
        def __init__(self):
            super().__init__()
            self.t0 = None

        def _on_step(self):
            if self.num_timesteps == warmup + 100:
                self.t0 = time.perf_counter()
            return True

    clock = Clock()
    model.learn(total_timesteps=warmup + 100 + steps, callback=clock)
    rate = steps / (time.perf_counter() - clock.t0)
    env.close()
    return rate


# ------------------------------------------------------------------------------ gustwind
def gustwind_rate(algo: str, batch: int, warmup: int, steps: int, seed: int, profile: str,
                  crossq_critic=None) -> float:
    from ray import tune

    from gustwind.env import GustyBipedEnv

    tune.register_env("gustwind_peer_biped", lambda cfg: GustyBipedEnv(**cfg))
    if algo == "sac":
        from algos.sac import make_config

        config = make_config(num_steps_sampled_before_learning_starts=warmup,
                             train_batch_size=batch)
    elif algo == "crossq":
        from algos.crossq import make_config

        config = make_config(num_steps_sampled_before_learning_starts=warmup,
                             train_batch_size=batch, actor_hiddens=[400, 300],
                             critic_hiddens=list(crossq_critic or [400, 300]))
    else:
        from algos.ddpg import make_config

        td3 = dict(twin_q=True, target_policy_noise=0.2, target_noise_clip=0.5, policy_delay=2)
        config = make_config(num_steps_sampled_before_learning_starts=warmup,
                             train_batch_size=batch, ou_theta=OU["theta"], ou_sigma=OU["sigma"],
                             ou_dt=OU["dt"], **(td3 if algo == "td3" else {}))
    config.env_runners(num_env_runners=0)
    config.environment("gustwind_peer_biped", env_config=_env_kwargs(profile)).debugging(seed=seed)
    config.reporting(min_sample_timesteps_per_iteration=256)
    algorithm = config.build_algo()
    try:
        result = algorithm.train()
        while result["env_runners"]["num_env_steps_sampled_lifetime"] <= warmup + 100:
            result = algorithm.train()
        start = result["env_runners"]["num_env_steps_sampled_lifetime"]
        t0 = time.perf_counter()
        while result["env_runners"]["num_env_steps_sampled_lifetime"] - start < steps:
            result = algorithm.train()
        sampled = result["env_runners"]["num_env_steps_sampled_lifetime"] - start
        return sampled / (time.perf_counter() - t0)
    finally:
        algorithm.stop()


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--batches", type=int, nargs="+", default=[64, 256])
    ap.add_argument("--algos", nargs="+", default=["ddpg", "td3", "sac"],
                    choices=["ddpg", "td3", "sac", "crossq"])
    ap.add_argument("--warmup", type=int, default=600)
    ap.add_argument("--steps", type=int, default=1500)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--repeats", type=int, default=1,
                    help="measure each row this many times, the libraries alternating")
    ap.add_argument("--profile", default="geared")
    ap.add_argument("--crossq-critic-hiddens", type=int, nargs="+", default=[400, 300],
                    help="the CrossQ rows' critic widths (both libraries)")
    args = ap.parse_args(argv)
    if args.repeats < 1:
        ap.error("--repeats: must be at least 1")

    import ray
    import torch

    torch.set_num_threads(1)
    ray.init(address="local", num_cpus=1, include_dashboard=False, log_to_driver=False,
             logging_level="ERROR")
    print(f"peer throughput | {platform.processor() or platform.machine()} | 1 torch thread | "
          f"GustyBiped level 3, profile {args.profile}, 400-300 nets (CrossQ critics "
          f"{args.crossq_critic_hiddens}), 1 update per env step, warm-up {args.warmup}, "
          f"{args.steps} timed env steps", flush=True)
    print(f"{'library':9s} {'algo':5s} {'batch':>5s} {'env steps/s':>12s}", flush=True)
    out = {}
    try:
        for batch in args.batches:
            for algo in args.algos:
                rates = {"sb3": [], "gustwind": []}
                for _ in range(args.repeats):
                    for lib, fn in (("sb3", sb3_rate), ("gustwind", gustwind_rate)):
                        rate = fn(algo, batch, args.warmup, args.steps, args.seed, args.profile,
                                  crossq_critic=args.crossq_critic_hiddens)
                        rates[lib].append(rate)
                        print(f"{lib:9s} {algo:5s} {batch:>5d} {rate:12.1f}", flush=True)
                for lib in rates:
                    out[(lib, algo, batch)] = float(np.median(rates[lib]))
                out[("pairs", algo, batch)] = [g / s for s, g in zip(rates["sb3"], rates["gustwind"])]
            for algo in args.algos:
                ratio = out[("gustwind", algo, batch)] / out[("sb3", algo, batch)]
                pairs = out[("pairs", algo, batch)]
                spread = (f" (medians of {args.repeats}; paired ratios {min(pairs):.2f}-"
                          f"{max(pairs):.2f})" if args.repeats > 1 else "")
                print(f"ratio gustwind/sb3 {algo} batch={batch}: {ratio:.2f}{spread}", flush=True)
    finally:
        ray.shutdown()
    return out


if __name__ == "__main__":
    main()
