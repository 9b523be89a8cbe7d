"""Cost of one gradient update: SAC's against DDPG's, same process, same nets (issue 12 item 5).

    nice -n 19 .venv/bin/python benchmarks/update_cost.py [--batches 64 256] [--updates 64] \
        [--repeats 3] [--threads 1] [--rows recipe recipe-l2 recipe-clip recipe-l2clip]

Builds each algorithm on GustyBiped (level 3, the paper's 400-300 nets, num_env_runners=0)
and times its learner's ``update_from_arrays`` (the flat-replay path the trials use) on the
same random batches: ``--updates`` sequential updates per call, after one untimed call,
best of ``--repeats``, the algorithms interleaved in each repeat. Rows: DDPG as the paper's (one critic, an actor step every update),
DDPG with TD3's changes (twin critics, target smoothing, actor every 2nd update), SAC
(twin critics, actor, entropy temperature) with the concat critics it uses by default, and
SAC with RLlib's multi-stream critics (``critic_layout: multi_stream``) for comparison. Prints ms per update and the line
``ratio sac/ddpg batch=B: R`` (the goal is <= 2.5).
"""
from __future__ import annotations

import argparse
import time

import numpy as np

from gustwind.config import DEFAULT_WIND_LEVEL


def _learner(name: str, settings: dict):
    import ray
    from ray.tune.registry import register_env

    from algos.registry import build_algorithm_config
    from gustrun.rllib_config import ENV_NAME, make_env

    if not ray.is_initialized():
        ray.init(address="local", num_cpus=1, include_dashboard=False, log_to_driver=False)
    register_env(ENV_NAME, make_env)
    config = build_algorithm_config(name, settings)
    config.environment(ENV_NAME, env_config={"wind_level": DEFAULT_WIND_LEVEL})
    config.env_runners(num_env_runners=0)
    config.debugging(seed=0)
    algo = config.build_algo()
    return algo, algo.learner_group._learner


def _arrays(rng, updates: int, batch: int, obs_dim: int = 44, act_dim: int = 10) -> dict:
    return {
        "obs": rng.standard_normal((updates, batch, obs_dim)).astype(np.float32),
        "actions": rng.uniform(-1, 1, (updates, batch, act_dim)).astype(np.float32),
        "rewards": rng.standard_normal((updates, batch)).astype(np.float32),
        "next_obs": rng.standard_normal((updates, batch, obs_dim)).astype(np.float32),
        "terminateds": (rng.random((updates, batch)) < 0.02).astype(np.float32),
    }


def time_updates(learners: dict, arrays: dict, repeats: int) -> dict:
    """Best-of-``repeats`` seconds per update of each learner, the learners interleaved in
    every repeat (so a busy machine slows them alike)."""
    n = arrays["obs"].shape[0]
    for learner in learners.values():
        learner.update_from_arrays(arrays, 0)  # untimed: allocations, first-call paths
    best = {row: float("inf") for row in learners}
    for _ in range(repeats):
        for row, learner in learners.items():
            t0 = time.perf_counter()
            learner.update_from_arrays(arrays, 0)
            best[row] = min(best[row], (time.perf_counter() - t0) / n)
    return best


ROWS = {
    "ddpg": ("ddpg", {}),
    "ddpg-td3": ("ddpg", {"twin_q": True, "target_policy_noise": 0.2, "policy_delay": 2}),
    "sac": ("sac", {}),
    "sac-multi_stream": ("sac", {"critic_layout": "multi_stream"}),  # RLlib's own critic
}
#: The walking recipe's update (experiments/ablate_recipe.yaml) without and with MathWorks'
#: L2 weight decay and gradient clip, alone and together (``--rows recipe ...``).
_RECIPE = {"twin_q": True, "target_policy_noise": 0.2, "policy_delay": 2,
           "critic_layout": "concat", "actor_weight_decay": 0.0, "critic_weight_decay": 0.0,
           "grad_clip": None}
_L2 = {"actor_weight_decay": 1e-5, "critic_weight_decay": 2e-4}
ROWS.update({
    "recipe": ("ddpg", _RECIPE),
    "recipe-l2": ("ddpg", {**_RECIPE, **_L2}),
    "recipe-clip": ("ddpg", {**_RECIPE, "grad_clip": 1.0}),
    "recipe-l2clip": ("ddpg", {**_RECIPE, **_L2, "grad_clip": 1.0}),
})
DEFAULT_ROWS = ["ddpg", "ddpg-td3", "sac", "sac-multi_stream"]


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--batches", type=int, nargs="+", default=[64, 256])
    ap.add_argument("--updates", type=int, default=64)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--rows", nargs="+", choices=sorted(ROWS), default=DEFAULT_ROWS,
                    help="which updates to time (default: the SAC/DDPG comparison)")
    args = ap.parse_args(argv)
    import torch

    torch.set_num_threads(args.threads)
    from algos.console import quiet_known_notices

    quiet_known_notices()
    learners = {}
    for row in args.rows:
        name, settings = ROWS[row]
        learners[row] = _learner(name, settings)[1]
    params = {row: sum(p.numel() for p in lr.module["default_policy"].parameters())
              for row, lr in learners.items()}
    print(f"torch threads {args.threads}; trainable + target parameters: "
          + ", ".join(f"{row} {n:,}" for row, n in params.items()), flush=True)
    for batch in args.batches:
        arrays = _arrays(np.random.default_rng(0), args.updates, batch)
        ms = {row: 1e3 * t for row, t in time_updates(learners, arrays, args.repeats).items()}
        print(f"batch {batch}: " + ", ".join(f"{row} {v:.2f} ms" for row, v in ms.items())
              + " per update", flush=True)
        if set(DEFAULT_ROWS) <= set(ms):
            print(f"ratio sac/ddpg batch={batch}: {ms['sac'] / ms['ddpg']:.2f}  "
                  f"(sac/ddpg-td3: {ms['sac'] / ms['ddpg-td3']:.2f}; RLlib's multi-stream "
                  f"critics: sac/ddpg {ms['sac-multi_stream'] / ms['ddpg']:.2f})", flush=True)
        if "recipe" in ms:
            print(f"ratio to recipe batch={batch}: " + ", ".join(
                f"{row} {v / ms['recipe']:.2f}" for row, v in ms.items() if row != "recipe"),
                flush=True)


if __name__ == "__main__":
    main()
