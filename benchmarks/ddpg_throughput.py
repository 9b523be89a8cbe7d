"""DDPG throughput: the full RLlib training loop against a bare PyTorch update loop.

    flock /tmp/gustwind-heavy.lock .venv/bin/python benchmarks/ddpg_throughput.py [--threads 1]

(a) env steps/s of algos.ddpg training on Pendulum-v1 through RLlib (Algorithm.train():
    EnvRunner sampling with OU-noise connector and callback, replay buffer, Learner
    updates, weight sync), at one gradient update per env step, batch 256, the paper's
    400-300 networks, one local env runner and the local learner;
(b) updates/s of a bare PyTorch loop doing the same update (same network classes,
    optimizers, clipping, soft targets, batch 256) on a fixed batch: the floor.

Both run in this one process with torch.set_num_threads(--threads); (b) is measured before
and after (a) and averaged. Prints both and the ratio (a)/(b) (goal >= 0.8).
"""
from __future__ import annotations

import argparse
import copy
import json
import time

import numpy as np


def bare_updates_per_s(obs_dim: int, act_dim: int, batch: int, seconds: float, seed: int = 0) -> float:
    """The same DDPG update as DDPGTorchLearner.update_from_arrays, written plainly."""
    import torch

    from algos.ddpg.ddpg_rl_module import DDPGActor, DDPGCritic

    torch.manual_seed(seed)
    actor, critic = DDPGActor(obs_dim, act_dim, [400, 300]), DDPGCritic(obs_dim, act_dim, [400, 300])
    t_actor, t_critic = copy.deepcopy(actor), copy.deepcopy(critic)
    a_opt = torch.optim.Adam(actor.parameters(), lr=1e-3, weight_decay=1e-5)
    c_opt = torch.optim.Adam(critic.parameters(), lr=1e-3, weight_decay=2e-4)
    rng = np.random.default_rng(seed)
    s = torch.from_numpy(rng.standard_normal((batch, obs_dim), dtype=np.float32))
    a = torch.from_numpy(rng.uniform(-1, 1, (batch, act_dim)).astype(np.float32))
    r = torch.from_numpy(rng.standard_normal(batch, dtype=np.float32))
    s2 = torch.from_numpy(rng.standard_normal((batch, obs_dim), dtype=np.float32))
    done = torch.zeros(batch)
    ap, cp = list(actor.parameters()), list(critic.parameters())
    tap, tcp = list(t_actor.parameters()), list(t_critic.parameters())

    def update():
        with torch.no_grad():
            y = r + 0.99 * (1 - done) * t_critic(s2, t_actor(s2))
        lq = ((critic(s, a) - y) ** 2).mean()
        c_opt.zero_grad(set_to_none=True)
        lq.backward()
        torch.nn.utils.clip_grad_norm_(cp, 1.0, foreach=True)
        c_opt.step()
        lmu = -critic(s, actor(s)).mean()
        for p, g in zip(ap, torch.autograd.grad(lmu, ap)):
            p.grad = g
        torch.nn.utils.clip_grad_norm_(ap, 1.0, foreach=True)
        a_opt.step()
        with torch.no_grad():
            torch._foreach_lerp_(tap, ap, 5e-3)
            torch._foreach_lerp_(tcp, cp, 5e-3)

    for _ in range(20):
        update()
    n, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        update()
        n += 1
    return n / (time.perf_counter() - t0)


def rllib_env_steps_per_s(batch: int, measure_steps: int, num_envs: int, seed: int = 0) -> dict:
    from algos.ddpg import make_config

    config = (
        make_config(train_batch_size=batch, updates_per_step=1.0, num_steps_sampled_before_learning_starts=1000)
        .environment("Pendulum-v1")
        .env_runners(num_env_runners=0, num_envs_per_env_runner=num_envs)
        .debugging(seed=seed)
    )
    algo = config.build_algo()
    try:
        # warm-up: fill past learning-starts and run one iteration with updates
        for _ in range(2):
            r = algo.train()
        steps0 = r["env_runners"]["num_env_steps_sampled_lifetime"]
        upd0 = r["learners"]["__all_modules__"]["num_updates_lifetime"]
        t0 = time.perf_counter()
        while True:
            r = algo.train()
            steps = r["env_runners"]["num_env_steps_sampled_lifetime"]
            if steps - steps0 >= measure_steps:
                break
        dt = time.perf_counter() - t0
        upd = r["learners"]["__all_modules__"]["num_updates_lifetime"]
        timers = r.get("timers", {})
    finally:
        algo.stop()
    return {
        "env_steps": steps - steps0,
        "updates": upd - upd0,
        "seconds": dt,
        "env_steps_per_s": (steps - steps0) / dt,
        "timers_s": {k: round(float(v), 4) for k, v in timers.items() if isinstance(v, (int, float))},
    }


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--threads", type=int, default=1, help="torch.set_num_threads for (a) and (b)")
    p.add_argument("--batch", type=int, default=256)
    p.add_argument("--steps", type=int, default=3000, help="env steps timed in (a)")
    p.add_argument("--bare-seconds", type=float, default=20.0)
    p.add_argument("--num-envs", type=int, default=1, help="sub-envs of the env runner in (a)")
    args = p.parse_args()

    import gymnasium as gym
    import ray
    import torch

    torch.set_num_threads(args.threads)
    env = gym.make("Pendulum-v1")
    obs_dim, act_dim = env.observation_space.shape[0], env.action_space.shape[0]
    ray.init(address="local", num_cpus=2, include_dashboard=False, log_to_driver=False)

    b1 = bare_updates_per_s(obs_dim, act_dim, args.batch, args.bare_seconds)
    a = rllib_env_steps_per_s(args.batch, args.steps, args.num_envs)
    b2 = bare_updates_per_s(obs_dim, act_dim, args.batch, args.bare_seconds)
    b = (b1 + b2) / 2
    print(json.dumps({"torch_threads": torch.get_num_threads(), "batch": args.batch,
                      "num_envs_per_env_runner": args.num_envs, "rllib": a}, indent=1))
    print(f"(b) bare PyTorch DDPG updates/s:            {b:8.1f}   (before {b1:.1f}, after {b2:.1f})")
    print(f"(a) RLlib DDPG env steps/s (1 update/step): {a['env_steps_per_s']:8.1f}   "
          f"({a['updates']} updates in {a['env_steps']} env steps)")
    print(f"ratio (a)/(b): {a['env_steps_per_s'] / b:.3f}   (goal >= 0.8)")
    ray.shutdown()


if __name__ == "__main__":
    main()
