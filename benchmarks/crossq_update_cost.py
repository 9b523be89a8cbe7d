"""Where a CrossQ update could be cheaper (issue 27 item 4), measured side by side (not a test).

    nice -n 19 .venv/bin/python benchmarks/crossq_update_cost.py [--critic-hiddens 256,256 400,300] \
        [--batch 256] [--updates 32] [--repeats 3] [--env-steps 400]

For each critic width, on GustyBiped's sizes (44 obs, 10 actions, 256-256 actor), one torch
thread, best of ``--repeats`` with the rows interleaved in every repeat:

1. ms per update of the learner (``update_from_arrays``, the trials' path) for: ``crossq``
   (the defaults: joint pass, batch renorm in actor and critics, policy delay 3);
   ``delay1`` (the policy and temperature every update); ``no-brn`` (no batch renorm
   anywhere); ``critic-brn`` (batch renorm in the critics only, a plain actor); ``droq`` (DroQ's update: target critics, dropout + LayerNorm, delay 20);
2. critic passes: ms of one critic forward + backward for the joint pass (2B rows at once,
   CrossQ's) against two passes (Q(s', a') without gradient, then Q(s, a): a critic with a
   target, SAC's and DroQ's shape); and the two Q nets' dense layers (ReLU between, no batch
   renorm) as two nets against one batched matmul over both (``torch.baddbmm``, what sbx's
   vmapped critics compute), forward + backward on 2B rows;
3. the optimizer: ms of one Adam step over the critics' parameters, fused (what the learner
   registers) against foreach and the per-tensor loop;
4. the env step's share: ms per ``env.step`` with random actions against the bare PyBullet
   loop of the same steps (benchmarks/env_throughput.py's timers), and what share of a
   UTD-1 env step (env step + one update) each takes.
"""
from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

OBS_DIM, ACT_DIM = 44, 10


def _learner(settings: dict):
    import gymnasium as gym

    from algos.crossq import make_config
    from algos.crossq.droq import make_config as droq_config

    name = settings.pop("algo", "crossq")
    make = droq_config if name == "droq" else make_config
    obs = gym.spaces.Box(-1, 1, (OBS_DIM,), np.float32)
    act = gym.spaces.Box(-1, 1, (ACT_DIM,), np.float32)
    config = make(**settings).environment(observation_space=obs, action_space=act)
    config.debugging(seed=0)
    return config.build_learner(env=None, spaces={"__env__": (obs, act),
                                                  "default_policy": (obs, act)})


def _arrays(rng, updates: int, batch: int) -> dict:
    return {
        "obs": rng.standard_normal((updates, batch, OBS_DIM)).astype(np.float32),
        "actions": rng.uniform(-1, 1, (updates, batch, ACT_DIM)).astype(np.float32),
        "rewards": rng.standard_normal((updates, batch)).astype(np.float32),
        "next_obs": rng.standard_normal((updates, batch, OBS_DIM)).astype(np.float32),
        "terminateds": (rng.random((updates, batch)) < 0.02).astype(np.float32),
    }


def _best(fns: dict, repeats: int, per: int = 1) -> dict:
    """Best-of-``repeats`` seconds per call / ``per`` of each function, interleaved."""
    for fn in fns.values():
        fn()  # untimed: allocations, first-call paths
    best = {k: float("inf") for k in fns}
    for _ in range(repeats):
        for k, fn in fns.items():
            t0 = time.perf_counter()
            fn()
            best[k] = min(best[k], (time.perf_counter() - t0) / per)
    return best


def update_rows(hiddens, batch, updates, repeats) -> dict:
    rows = {
        "crossq": {},
        "delay1": {"policy_delay": 1},
        "no-brn": {"batch_renorm": False, "actor_batch_renorm": False},
        "critic-brn": {"actor_batch_renorm": False},
        "droq": {"algo": "droq", "updates_per_step": 1.0},
    }
    arrays = _arrays(np.random.default_rng(0), updates, batch)
    learners = {row: _learner({**s, "critic_hiddens": list(hiddens), "train_batch_size": batch})
                for row, s in rows.items()}
    fns = {row: (lambda lr=lr: lr.update_from_arrays(arrays, 0)) for row, lr in learners.items()}
    return _best(fns, repeats, per=updates), learners["crossq"]


def critic_pass_rows(learner, batch, repeats, calls: int = 16) -> dict:
    import torch

    critic = learner.module["default_policy"].unwrapped().critic
    rng = torch.Generator().manual_seed(0)
    s, s2 = torch.randn(batch, OBS_DIM, generator=rng), torch.randn(batch, OBS_DIM, generator=rng)
    a, a2 = torch.rand(batch, ACT_DIM, generator=rng), torch.rand(batch, ACT_DIM, generator=rng)

    def joint():
        for _ in range(calls):
            q = critic(torch.cat([s, s2]), torch.cat([a, a2]))
            q[:batch].sum().backward()

    def two_passes():
        for _ in range(calls):
            with torch.no_grad():
                critic(s2, a2)
            critic(s, a).sum().backward()

    widths = [OBS_DIM + ACT_DIM] + [m.out_features for m in critic.q1
                                    if isinstance(m, torch.nn.Linear)]
    x = torch.randn(2 * batch, widths[0], generator=rng)
    ws = [torch.randn(2, i, o, generator=rng).mul_(i ** -0.5).requires_grad_(True)
          for i, o in zip(widths[:-1], widths[1:])]
    bs = [torch.zeros(2, 1, o).requires_grad_(True) for o in widths[1:]]

    def two_nets():
        for _ in range(calls):
            out = 0.0
            for k in range(2):
                h = x
                for j, (w, b) in enumerate(zip(ws, bs)):
                    h = torch.addmm(b[k], h, w[k])
                    h = torch.relu(h) if j < len(ws) - 1 else h
                out = out + h.sum()
            out.backward()

    def one_bmm():
        for _ in range(calls):
            h = x.expand(2, *x.shape)
            for j, (w, b) in enumerate(zip(ws, bs)):
                h = torch.baddbmm(b, h, w)
                h = torch.relu(h) if j < len(ws) - 1 else h
            h.sum().backward()

    return _best({"joint pass (2B rows)": joint, "two passes (B + B)": two_passes,
                  "dense layers, 2 nets": two_nets, "dense layers, 1 bmm": one_bmm},
                 repeats, per=calls)


def adam_rows(learner, repeats, calls: int = 64) -> dict:
    import torch

    params = [p.detach().clone().requires_grad_(True)
              for p in learner.module["default_policy"].unwrapped().critic.parameters()]
    for p in params:
        p.grad = torch.randn_like(p) * 1e-3
    opts = {"fused": torch.optim.Adam(params, betas=(0.5, 0.999), fused=True),
            "foreach": torch.optim.Adam(params, betas=(0.5, 0.999), foreach=True),
            "per-tensor loop": torch.optim.Adam(params, betas=(0.5, 0.999), foreach=False)}

    def stepper(opt):
        def run():
            for _ in range(calls):
                opt.step()
        return run

    return _best({k: stepper(o) for k, o in opts.items()}, repeats, per=calls)


def env_rows(env_steps, repeats) -> dict:
    from env_throughput import time_bare, time_env

    env_s = bare_s = 0.0
    for _ in range(repeats):
        env_s += time_env("random", env_steps, 3, 0, profile="mathworks")[0]
        bare_s += time_bare("random", env_steps, 3, 0, profile="mathworks")
    n = env_steps * repeats
    return {"env.step": env_s / n, "bare PyBullet loop": bare_s / n}


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--critic-hiddens", nargs="+", default=["256,256", "400,300"],
                    help="critic widths to measure, each as W1,W2")
    ap.add_argument("--batch", type=int, default=256)
    ap.add_argument("--updates", type=int, default=32)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--env-steps", type=int, default=400)
    args = ap.parse_args(argv)
    import torch

    torch.set_num_threads(1)
    from algos.console import quiet_known_notices

    quiet_known_notices()
    print(f"CrossQ update cost | 1 torch thread | batch {args.batch} | obs {OBS_DIM}, actions "
          f"{ACT_DIM}, actor 256-256 | best of {args.repeats}", flush=True)
    env = env_rows(args.env_steps, args.repeats)
    print("env (mathworks, level 3, random actions): " + ", ".join(
        f"{k} {1e3 * v:.2f} ms" for k, v in env.items())
        + f" per control step; env/bare {env['env.step'] / env['bare PyBullet loop']:.2f}",
        flush=True)
    for spec in args.critic_hiddens:
        hiddens = [int(w) for w in spec.split(",")]
        ups, learner = update_rows(hiddens, args.batch, args.updates, args.repeats)
        print(f"critic {hiddens}: updates " + ", ".join(
            f"{k} {1e3 * v:.2f} ms" for k, v in ups.items()), flush=True)
        passes = critic_pass_rows(learner, args.batch, args.repeats)
        print(f"critic {hiddens}: critic fwd+bwd " + ", ".join(
            f"{k} {1e3 * v:.2f} ms" for k, v in passes.items()), flush=True)
        adam = adam_rows(learner, args.repeats)
        print(f"critic {hiddens}: critic Adam step " + ", ".join(
            f"{k} {1e3 * v:.3f} ms" for k, v in adam.items()), flush=True)
        step = env["env.step"] + ups["crossq"]
        print(f"critic {hiddens}: a UTD-1 env step = env {1e3 * env['env.step']:.2f} ms + update "
              f"{1e3 * ups['crossq']:.2f} ms: env share {env['env.step'] / step:.0%} (bare "
              f"physics {env['bare PyBullet loop'] / step:.0%}); at most {1 / step:.0f} env "
              "steps/s on one core, before sampling and loop overheads", flush=True)


if __name__ == "__main__":
    main()
