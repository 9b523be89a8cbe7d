"""DDPG throughput: the full RLlib training loop against a bare PyTorch update loop.

    flock /tmp/gustwind-heavy.lock .venv/bin/python benchmarks/ddpg_throughput.py [--threads 1]

(a) env steps/s of algos.ddpg training on Pendulum-v1 through RLlib (Algorithm.train():
    EnvRunner sampling with OU-noise connector and callback, replay buffer, Learner
    updates, weight sync), at one gradient update per env step, batch 256, the paper's
    400-300 networks, one local env runner and the local learner;
(b) updates/s of a bare PyTorch loop doing the same update (same network classes,
    optimizers, clipping, soft targets, batch 256) on a fixed batch: the floor.

Both run in this one process with torch.set_num_threads(--threads), alternating in short
blocks (so load from other processes hits both alike); prints both rates by wall-clock
and per CPU-second of this process, and the ratios (a)/(b) (goal >= 0.8).
"""
from __future__ import annotations

import argparse
import copy
import json
import time

import numpy as np


def make_bare_update(obs_dim: int, act_dim: int, batch: int, seed: int = 0):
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
    return update


def make_rllib_algo(batch: int, num_envs: int, block_steps: int, seed: int = 0):
    from algos.ddpg import make_config

    config = (
        make_config(train_batch_size=batch, updates_per_step=1.0, num_steps_sampled_before_learning_starts=1000)
        .environment("Pendulum-v1")
        .env_runners(num_env_runners=0, num_envs_per_env_runner=num_envs)
        .reporting(min_sample_timesteps_per_iteration=block_steps)
        .debugging(seed=seed)
    )
    algo = config.build_algo()
    # warm-up: fill past learning-starts and run iterations with updates
    while algo.train()["env_runners"]["num_env_steps_sampled_lifetime"] < 1000 + 2 * block_steps:
        pass
    return algo


def _counters(result):
    return (result["env_runners"]["num_env_steps_sampled_lifetime"],
            result["learners"]["__all_modules__"]["num_updates_lifetime"])


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--threads", type=int, default=1, help="torch.set_num_threads for (a) and (b)")
    p.add_argument("--batch", type=int, default=256)
    p.add_argument("--blocks", type=int, default=8, help="alternating (a)/(b) measurement blocks")
    p.add_argument("--block-steps", type=int, default=256, help="env steps of (a) per block")
    p.add_argument("--num-envs", type=int, default=1, help="sub-envs of the env runner in (a)")
    args = p.parse_args()

    import gymnasium as gym
    import ray
    import torch

    torch.set_num_threads(args.threads)
    env = gym.make("Pendulum-v1")
    obs_dim, act_dim = env.observation_space.shape[0], env.action_space.shape[0]
    ray.init(address="local", num_cpus=2, include_dashboard=False, log_to_driver=False)

    bare = make_bare_update(obs_dim, act_dim, args.batch)
    algo = make_rllib_algo(args.batch, args.num_envs, args.block_steps)
    # (a) and (b) alternate in short blocks so that load from other processes on a shared
    # machine hits both alike; wall-clock and this process's CPU time are both summed.
    a_wall = a_cpu = b_wall = b_cpu = 0.0
    a_steps = a_updates = b_updates = 0
    steps0, upd0 = _counters(algo.train())
    for _ in range(args.blocks):
        w, c = time.perf_counter(), time.process_time()
        result = algo.train()
        a_wall += time.perf_counter() - w
        a_cpu += time.process_time() - c
        steps, upd = _counters(result)
        a_steps, a_updates = steps - steps0, upd - upd0
        n = args.block_steps
        w, c = time.perf_counter(), time.process_time()
        for _ in range(n):
            bare()
        b_wall += time.perf_counter() - w
        b_cpu += time.process_time() - c
        b_updates += n
    timers = {k: round(float(v), 4) for k, v in result.get("timers", {}).items()
              if isinstance(v, (int, float))}
    algo.stop()
    a_rate, b_rate = a_steps / a_wall, b_updates / b_wall
    a_rate_cpu, b_rate_cpu = a_steps / a_cpu, b_updates / b_cpu
    print(json.dumps({"torch_threads": torch.get_num_threads(), "batch": args.batch,
                      "num_envs_per_env_runner": args.num_envs, "blocks": args.blocks,
                      "rllib_env_steps": a_steps, "rllib_updates": a_updates,
                      "last_iteration_timers_s": timers}, indent=1))
    print(f"(b) bare PyTorch DDPG updates/s:            {b_rate:8.1f} wall   {b_rate_cpu:8.1f} per CPU-s")
    print(f"(a) RLlib DDPG env steps/s (1 update/step): {a_rate:8.1f} wall   {a_rate_cpu:8.1f} per CPU-s"
          f"   ({a_updates} updates in {a_steps} env steps)")
    print(f"ratio (a)/(b): {a_rate / b_rate:.3f} wall, {a_rate_cpu / b_rate_cpu:.3f} CPU   (goal >= 0.8)")
    ray.shutdown()


if __name__ == "__main__":
    main()
