"""What flushing subnormal floats saves, on the states of real trials (algos.subnormals).

    nice -n 19 .venv/bin/python benchmarks/subnormals.py CHECKPOINT [CHECKPOINT ...] \
        [--updates 64] [--repeats 3] [--steps 2000]

Restores each DDPG or SAC checkpoint (its learner with Adam's moments, and its flat replay
buffer), counts the subnormal floats in the weights and in Adam's moment estimates, and times
in one process, the two modes interleaved and each timed call starting from the same saved
learner state (subnormals that a flushed update would zero are back for the next call):

  - ``--updates`` learner updates (``update_from_arrays``) on batches from the checkpoint's
    own buffer, best of ``--repeats``;
  - ``--steps`` forward passes of the policy on single observations, as an env runner
    samples, best of ``--repeats``.

Prints ms per update and per forward pass without and with flushing, and their ratio.
"""
from __future__ import annotations

import argparse
import copy
import time

import numpy as np

TINY = float(np.finfo(np.float32).tiny)


def subnormal_counts(learner) -> dict:
    """Subnormal float32 entries of the module's parameters and of each Adam moment."""
    import torch
    from ray.rllib.core import DEFAULT_MODULE_ID

    def count(tensors):
        tensors = list(tensors)
        hits = sum(int(((t.abs() > 0) & (t.abs() < TINY)).sum()) for t in tensors)
        return hits, sum(t.numel() for t in tensors)

    with torch.no_grad():
        out = {"weights": count(p.detach() for p in learner.module[DEFAULT_MODULE_ID].parameters())}
        for name, optimizer in learner.get_optimizers_for_module(DEFAULT_MODULE_ID):
            for key in ("exp_avg", "exp_avg_sq"):
                out[f"{name} {key}"] = count(
                    s[key] for s in optimizer.state.values() if key in s)
    return out


def _timed(fn, flush: bool) -> float:
    import torch

    torch.set_flush_denormal(flush)
    try:
        t0 = time.perf_counter()
        fn()
        return time.perf_counter() - t0
    finally:
        torch.set_flush_denormal(False)


def measure(checkpoint: str, updates: int, repeats: int, steps: int) -> dict:
    import torch
    from ray.rllib.algorithms.algorithm import Algorithm
    from ray.rllib.core.columns import Columns

    algo = Algorithm.from_checkpoint(checkpoint)
    torch.set_flush_denormal(False)  # building the learner set it (algos.subnormals)
    try:
        learner = algo.learner_group._learner
        buffer = algo.flat_replay_buffer()
        if learner is None or buffer is None or len(buffer) == 0:
            raise SystemExit(f"{checkpoint}: needs a local learner and a stored flat buffer")
        batch = int(algo.config.train_batch_size_per_learner)
        counts = subnormal_counts(learner)
        saved = copy.deepcopy(learner.get_state())
        arrays = buffer.sample(batch, num_batches=updates)
        module = algo.env_runner.module
        obs = torch.as_tensor(buffer.sample(1, num_batches=steps)["obs"])

        def update():
            learner.update_from_arrays(arrays, 0)

        def forward():
            with torch.no_grad():
                for i in range(steps):
                    module.forward_inference({Columns.OBS: obs[i]})

        best = {}
        for _ in range(repeats):
            for flush in (False, True):
                learner.set_state(copy.deepcopy(saved))
                for what, fn, n in (("update", update, updates), ("forward", forward, steps)):
                    t = _timed(fn, flush) / n
                    best[what, flush] = min(best.get((what, flush), float("inf")), t)
        return {"batch": batch, "counts": counts, "best": best}
    finally:
        algo.stop()


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("checkpoints", nargs="+")
    ap.add_argument("--updates", type=int, default=64)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--steps", type=int, default=2000)
    args = ap.parse_args(argv)
    import ray
    import torch
    from ray.tune.registry import register_env

    from algos.console import quiet_known_notices
    from gustrun.rllib_config import ENV_NAME, make_env

    torch.set_num_threads(1)
    quiet_known_notices()
    ray.init(address="local", num_cpus=1, include_dashboard=False, log_to_driver=False)
    register_env(ENV_NAME, make_env)
    for checkpoint in args.checkpoints:
        r = measure(checkpoint, args.updates, args.repeats, args.steps)
        print(checkpoint, flush=True)
        print("  subnormal: " + ", ".join(f"{k} {a:,} of {b:,}" for k, (a, b) in r["counts"].items()))
        b = r["best"]
        print(f"  update (batch {r['batch']}): {1e3 * b['update', False]:.2f} ms, flushed "
              f"{1e3 * b['update', True]:.2f} ms, ratio {b['update', False] / b['update', True]:.2f}")
        print(f"  forward (1 obs): {1e3 * b['forward', False]:.3f} ms, flushed "
              f"{1e3 * b['forward', True]:.3f} ms, ratio {b['forward', False] / b['forward', True]:.2f}",
              flush=True)


if __name__ == "__main__":
    main()
