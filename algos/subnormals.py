"""Subnormal floats flushed to zero in the processes that train and sample.

Why: on x86 CPUs, arithmetic with subnormal floats (float32 magnitudes below 1.2e-38) runs
far slower than with normal ones. Adam's moment estimates collect them as training goes on,
and with L2 weight decay the weights do too, so an update (and the policy's forward pass in
the env runners) grows slower over a run. Flushing them to zero (the CPU's flush-to-zero and
denormals-are-zero modes, ``torch.set_flush_denormal``) keeps the cost of an update what it
was at the start; values that small are far below anything the nets learn from.

The mode belongs to a thread, so it is set in the thread that does the torch work: each
learner's ``build()`` (algos.ddpg, algos.sac, algos.a3c) and the trials' env creator
(``gustrun.rllib_config.make_env``), since Ray runs an actor's tasks on the thread that built
it. ``benchmarks/subnormals.py`` measures what it saves on restored checkpoints.
"""
from __future__ import annotations


def flush_subnormals() -> bool:
    """Flush subnormal floats to zero in this thread's torch CPU arithmetic; False where the
    CPU has no such mode (then nothing changes)."""
    import torch

    return bool(torch.set_flush_denormal(True))


def flushes_subnormals() -> bool:
    """Whether this thread's torch CPU arithmetic flushes subnormals (checks, tests)."""
    import torch

    subnormal = torch.full((8,), 1e-39, dtype=torch.float32)
    return bool((subnormal * 1.0).eq(0.0).all())
