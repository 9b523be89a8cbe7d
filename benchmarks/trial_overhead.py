"""What the real trial path costs over the bare algorithm (issue 12 item 3), in one run.

    nice -n 19 .venv/bin/python benchmarks/trial_overhead.py \
        [--file experiments/probe_td3_d_full.yaml] [--warmup 6000] [--steps 6000] \
        [--checkpoint-every 2] [--repeats 1]

The same trial (the file's first trial: its algorithm settings, env settings, seed and
iteration size) is trained twice, alternately, ``--repeats`` times each:

- **bare**: ``Algorithm.train()`` in a loop in this process's local Ray (1 CPU), the algorithm
  built from the same settings by ``algos.registry`` with nothing of gustrun around it
  (no Tune, no gustrun callbacks, no MLflow, no checkpoints);
- **cli**: ``gustwind train FILE --local`` in a subprocess: a Tune trial
  (gustrun.trainable.GustTrial), its per-episode metrics callback, MLflow tracking with
  per-episode logging into a fresh sqlite store, checkpoints every ``--checkpoint-every``
  iterations with the replay buffer, and the final evaluation (outside the timed window).

Untimed: start-up and the iterations until ``--warmup`` env steps (past the learning start,
so the timed window has one update per env step). Timed: the iterations after it, until
``--steps`` more env steps. bare: wall time of those ``train()`` calls. cli: wall time between
the trial's results at the window's ends (Tune's ``timestamp``, whole seconds, so the window
should be >= 100 s), which includes checkpointing and whatever the driver's tracking takes
from the machine; ``in step()`` is Tune's ``time_this_iter_s`` sum (the trial's own train
time). Prints one line per run and ``ratio cli/bare (wall): R`` (the goal is <= 1.10).
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _trial_spec(path: str, budget: int, checkpoint_every: int):
    from gustrun.schema import load_experiment

    exp = load_experiment(path, overrides=(f"budget.env_steps={budget}",
                                           f"checkpoint.every_iterations={checkpoint_every}"))
    return exp.trials()[0].spec()


def bare(spec, warmup: int, steps: int) -> dict:
    """env steps/s of Algorithm.train() alone over the window (warmup, warmup + steps]."""
    import ray
    from ray.tune.registry import register_env

    from algos.registry import build_algorithm_config
    from gustrun.rllib_config import ENV_NAME, make_env

    ray.init(address="local", num_cpus=1, include_dashboard=False, log_to_driver=False)
    try:
        register_env(ENV_NAME, make_env)
        config = build_algorithm_config(spec.algorithm, spec.algorithm_settings)
        config.environment(ENV_NAME, env_config={"wind_level": spec.wind_level,
                                                 **spec.env.env_kwargs()})
        config.env_runners(num_env_runners=0)
        config.debugging(seed=int(spec.seed))
        config.reporting(min_sample_timesteps_per_iteration=int(spec.budget.iteration_env_steps))
        algo = config.build_algo()
        sampled = lambda r: int(r["env_runners"]["num_env_steps_sampled_lifetime"])  # noqa: E731
        n = 0
        while n < warmup:
            n = sampled(algo.train())
        start_steps, t0 = n, time.perf_counter()
        while n < start_steps + steps:
            n = sampled(algo.train())
        wall = time.perf_counter() - t0
        algo.stop()
    finally:
        ray.shutdown()
    return {"path": "bare", "env_steps": n - start_steps, "wall_s": wall,
            "env_steps_per_s": (n - start_steps) / wall}


def cli(path: str, warmup: int, steps: int, checkpoint_every: int, seed: int) -> dict:
    """env steps/s of the trial through `gustwind train` over the same window."""
    with tempfile.TemporaryDirectory(prefix="gw-overhead-") as tmp:
        cmd = [os.path.join(os.path.dirname(sys.executable), "gustwind"), "train", path,
               "--local", "--seed", str(seed),
               "--set", f"budget.env_steps={warmup + steps}",
               "--set", f"checkpoint.every_iterations={checkpoint_every}",
               "--set", "evaluation.episodes=1", "--set", "evaluation.wind_levels=[3]",
               "--set", "resources.local_num_cpus=1",
               "--storage", os.path.join(tmp, "runs"),
               "--tracking-uri", f"sqlite:///{tmp}/mlflow.db"]
        done = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
        if done.returncode != 0:
            raise SystemExit(f"gustwind train failed ({done.returncode}):\n{done.stderr[-3000:]}")
        results = []
        for dirpath, _, files in os.walk(os.path.join(tmp, "runs")):
            if "result.json" in files:
                with open(os.path.join(dirpath, "result.json")) as fh:
                    results = [json.loads(line) for line in fh if line.strip()]
        checkpoints = sum(1 for r in results if r.get("should_checkpoint"))
    first = next(r for r in results if r["env_steps_total"] >= warmup)
    window = [r for r in results if r["env_steps_total"] > first["env_steps_total"]]
    last = next((r for r in window if r["env_steps_total"] >= first["env_steps_total"] + steps),
                window[-1])
    window = [r for r in window if r["env_steps_total"] <= last["env_steps_total"]]
    n = last["env_steps_total"] - first["env_steps_total"]
    wall = last["timestamp"] - first["timestamp"]
    in_step = sum(r["time_this_iter_s"] for r in window)
    return {"path": "cli", "env_steps": n, "wall_s": float(wall), "in_step_s": in_step,
            "env_steps_per_s": n / wall, "in_step_env_steps_per_s": n / in_step,
            "checkpoints_in_run": checkpoints}


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--file", default=os.path.join(ROOT, "experiments", "probe_td3_d_full.yaml"))
    ap.add_argument("--warmup", type=int, default=6000)
    ap.add_argument("--steps", type=int, default=6000)
    ap.add_argument("--checkpoint-every", type=int, default=2)
    ap.add_argument("--repeats", type=int, default=1)
    args = ap.parse_args(argv)
    spec = _trial_spec(args.file, args.warmup + args.steps, args.checkpoint_every)
    print(f"trial {spec.trial} of {os.path.relpath(args.file, ROOT)}: warm-up {args.warmup} "
          f"env steps untimed, then {args.steps} timed; torch threads 1", flush=True)
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    import torch

    from algos.console import quiet_known_notices

    quiet_known_notices()
    torch.set_num_threads(1)
    rows = []
    for _ in range(args.repeats):
        for run in (lambda: bare(spec, args.warmup, args.steps),
                    lambda: cli(args.file, args.warmup, args.steps, args.checkpoint_every,
                                int(spec.seed))):
            row = run()
            rows.append(row)
            print(json.dumps({k: round(v, 2) if isinstance(v, float) else v
                              for k, v in row.items()}), flush=True)
    mean = lambda path, key: sum(r[key] for r in rows if r["path"] == path) / args.repeats  # noqa: E731
    b, c = mean("bare", "env_steps_per_s"), mean("cli", "env_steps_per_s")
    print(f"bare {b:.1f} env steps/s, cli {c:.1f} env steps/s (wall), "
          f"{mean('cli', 'in_step_env_steps_per_s'):.1f} (in step())")
    print(f"ratio cli/bare (wall): {b / c:.3f}")


if __name__ == "__main__":
    main()
