"""A gait found by an optimiser, not by hand: CMA-ES over the scripted gait's parameters.

The closed-loop gait of :mod:`gustwind.sanity` (phase-based joint targets, PD, ankle and
hip-roll balance feedback) has 10 parameters (:data:`BOUNDS`). CMA-ES (the ``cma`` package)
searches them, in [0, 1]-scaled coordinates, for the largest mean return over a few seeded
episodes at one wind level. The result is a small JSON file: the parameters, the env settings
it was tuned on, and how it did. It is a non-learning baseline and a teacher for learners.

    python -m gustwind.gaits optimise --profile mathworks --wind-level 3 --episodes 3 \\
        --generations 30 --out docs/results/gaits/mathworks.json
    python -m gustwind.gaits replay docs/results/gaits/mathworks.json --wind-level 3 --episodes 10

``replay`` runs the gait through :func:`gustwind.rollout.evaluate_policy` (evaluation seeds
10000 on) and prints per-episode lines; its last line is JSON with ``walked_fraction`` (the
stable-walking verdict), ``survived_fraction``, ``return_mean``, ``speed_mps_mean``.
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time

import numpy as np

from gustwind.sanity import GaitConfig, ScriptedGait
from gustwind.config import add_wind_level_option

#: The searched GaitConfig fields and their ranges (low, high).
BOUNDS: dict[str, tuple[float, float]] = {
    "period_s": (0.18, 0.9),
    "roll_amplitude_rad": (0.0, 0.2),
    "lift_rad": (0.0, 0.3),
    "stride_rad": (0.0, 0.4),
    "balance_speed_gain": (-1.0, 2.0),
    "balance_pitch_gain": (-1.0, 3.0),
    "wind_lean_gain": (0.0, 2.0),
    "lateral_speed_gain": (-0.5, 1.0),
    "torso_lean_rad": (-0.1, 0.3),
    "kp_nm_per_rad": (0.3, 5.0),
    "stride_speed_gain": (-0.3, 0.6),
}
NAMES = tuple(BOUNDS)
#: The first seed of the held-out episodes that choose among the finalists.
VALIDATION_SEED = 1000
#: The actuator torque scale BOUNDS' stiffness range was set for (geared: 0.45 N m stall).
BOUNDS_TORQUE_NM = 0.45


def bounds_for(max_torque_nm: float) -> dict[str, tuple[float, float]]:
    """BOUNDS with the PD stiffness range scaled to the actuator's torque scale: the same
    stiffness as a share of the torque an action of 1 gives. On `mathworks` (3 N m, and 1 N m
    per rad/s of joint damping) geared's 0.3-5 N m/rad would make a joint settle on its
    target with a time constant of 0.2-3 s, slower than any step; scaled, 2-33 N m/rad
    (0.03-0.5 s)."""
    scale = float(max_torque_nm) / BOUNDS_TORQUE_NM
    out = dict(BOUNDS)
    lo, hi = BOUNDS["kp_nm_per_rad"]
    out["kp_nm_per_rad"] = (lo * scale, hi * scale)
    return out


def to_config(unit: np.ndarray, control_period_s: float = 0.025,
              bounds: dict[str, tuple[float, float]] = BOUNDS) -> GaitConfig:
    """GaitConfig from [0, 1]-scaled coordinates (clipped into the box)."""
    u = np.clip(np.asarray(unit, dtype=float), 0.0, 1.0)
    values = {name: lo + float(x) * (hi - lo) for (name, (lo, hi)), x in zip(bounds.items(), u)}
    return GaitConfig(control_period_s=control_period_s, **values)


def to_unit(config: GaitConfig, bounds: dict[str, tuple[float, float]] = BOUNDS) -> np.ndarray:
    """The [0, 1]-scaled coordinates of ``config``'s searched fields."""
    return np.array([(getattr(config, n) - lo) / (hi - lo) for n, (lo, hi) in bounds.items()])


def make_gait(env, config: GaitConfig) -> ScriptedGait:
    return ScriptedGait(env.nominal_joint_angles_rad, env.config.actuator.max_torque_nm, config)


def episode_returns(config: GaitConfig, env, seeds) -> list[float]:
    """Return of the gait in one episode per seed on ``env`` (reused across calls)."""
    from gustwind.rollout import run_episode

    gait = make_gait(env, config)
    return [run_episode(env, gait, seed=int(seed)).total_return for seed in seeds]


def optimise(*, env_kwargs: dict, wind_level: int, episodes: int, generations: int,
             popsize: int, sigma0: float, seed: int, start: GaitConfig = GaitConfig(),
             validation_episodes: int = 10, finalists: int = 6, log=print) -> dict:
    """CMA-ES on the mean return over ``episodes`` seeded episodes (seeds 0..episodes-1).

    The best candidate on a few seeds is partly the luckiest one (a 3-seed winner of 141
    walked 6 of 10 test episodes): with ``validation_episodes`` > 0 the ``finalists``
    generation bests with the highest objective, and the search's final mean, are scored
    again on that many other seeds (VALIDATION_SEED on; the replay's test seeds are 10000 on),
    and the one with the highest validation return is the result."""
    import cma

    from gustwind.env import GustyBipedEnv

    env = GustyBipedEnv(wind_level=wind_level, **env_kwargs)
    period = env.control_period_s
    bounds = bounds_for(env.config.actuator.max_torque_nm)
    if start == GaitConfig():  # the default start's stiffness, at this actuator's scale
        lo, hi = BOUNDS["kp_nm_per_rad"]
        share = (start.kp_nm_per_rad - lo) / (hi - lo)
        lo, hi = bounds["kp_nm_per_rad"]
        start = dataclasses.replace(start, kp_nm_per_rad=lo + share * (hi - lo))
    seeds = list(range(episodes))
    es = cma.CMAEvolutionStrategy(
        np.clip(to_unit(start, bounds), 0.0, 1.0), sigma0,
        {"bounds": [0.0, 1.0], "popsize": popsize, "seed": seed + 1, "verbose": -9},
    )
    best_x, best_f, t0 = None, -np.inf, time.perf_counter()
    bests: list[tuple[float, np.ndarray]] = []  # each generation's best
    validation = None
    try:
        for gen in range(generations):
            xs = es.ask()
            fs = [float(np.mean(episode_returns(to_config(x, period, bounds), env, seeds)))
                  for x in xs]
            es.tell(xs, [-f for f in fs])
            i = int(np.argmax(fs))
            bests.append((fs[i], np.array(xs[i])))
            if fs[i] > best_f:
                best_x, best_f = np.array(xs[i]), fs[i]
            log(f"generation {gen + 1:>3}/{generations}  best {max(fs):8.2f}  mean "
                f"{np.mean(fs):8.2f}  best so far {best_f:8.2f}  ({time.perf_counter() - t0:.0f} s)")
        if validation_episodes > 0 and bests:
            held_out = list(range(VALIDATION_SEED, VALIDATION_SEED + validation_episodes))
            pool = [x for _, x in sorted(bests, key=lambda fx: -fx[0])[:finalists]]
            pool.append(np.clip(np.asarray(es.result.xfavorite, dtype=float), 0.0, 1.0))
            scored = []
            for k, x in enumerate(pool):
                config = to_config(x, period, bounds)
                v = float(np.mean(episode_returns(config, env, held_out)))
                f = float(np.mean(episode_returns(config, env, seeds)))
                scored.append((v, f, x))
                log(f"finalist {k + 1}/{len(pool)}{' (search mean)' if k == len(pool) - 1 else ''}"
                    f"  objective {f:8.2f}  validation {v:8.2f}")
            validation, best_f, best_x = max(scored, key=lambda vfx: vfx[0])
    finally:
        env.close()
    config = to_config(best_x, period, bounds)
    return {
        "gait": {n: getattr(config, n) for n in NAMES},
        "env": {"wind_level": wind_level, **env_kwargs},
        "optimiser": {"method": "CMA-ES (cma)", "episodes": episodes, "generations": generations,
                      "popsize": popsize, "sigma0": sigma0, "seed": seed,
                      "bounds": {n: list(b) for n, b in bounds.items()},
                      "objective": "mean return over seeds 0..episodes-1",
                      "best_objective": best_f,
                      "validation": None if validation is None else {
                          "episodes": validation_episodes, "first_seed": VALIDATION_SEED,
                          "finalists": finalists, "return_mean": validation},
                      "seconds": round(time.perf_counter() - t0, 1)},
    }


def load(path: str) -> tuple[GaitConfig, dict]:
    """(GaitConfig, env settings) from an optimised-gait file."""
    with open(path) as fh:
        data = json.load(fh)
    try:
        gait = data["gait"]
        env = dict(data.get("env", {}))
    except (KeyError, TypeError):
        raise ValueError(f"{path}: not a gait file (expected keys 'gait' and 'env')") from None
    unknown = sorted(set(gait) - {f.name for f in dataclasses.fields(GaitConfig)})
    if unknown:
        raise ValueError(f"{path}: unknown gait parameter(s) {unknown}")
    env.pop("wind_level", None)
    return GaitConfig(**gait), env


def replay(path: str, *, wind_level: int, episodes: int, seed: int = 10_000,
           settings: dict | None = None):
    """Evaluate a gait file (its env settings, with ``settings`` over them, e.g. another
    wind direction); returns the EvaluationSummary."""
    from gustwind.env import GustyBipedEnv
    from gustwind.rollout import evaluate_policy

    config, env_kwargs = load(path)
    env_kwargs = {**env_kwargs, **(settings or {})}
    probe = GustyBipedEnv(wind_level=wind_level, **env_kwargs)
    gait = make_gait(probe, dataclasses.replace(config, control_period_s=probe.control_period_s))
    probe.close()
    return evaluate_policy(gait, env_kwargs, wind_level=wind_level, episodes=episodes, seed=seed)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m gustwind.gaits", description=__doc__.split("\n")[0])
    sub = ap.add_subparsers(dest="command", required=True)
    o = sub.add_parser("optimise", help="tune the scripted gait with CMA-ES")
    o.add_argument("--profile", default="mathworks")
    o.add_argument("--reward", default="reshaped")
    add_wind_level_option(o)
    o.add_argument("--episodes", type=int, default=3)
    o.add_argument("--generations", type=int, default=30)
    o.add_argument("--popsize", type=int, default=10)
    o.add_argument("--sigma0", type=float, default=0.25)
    o.add_argument("--validation-episodes", type=int, default=10,
                   help="held-out episodes that choose among the finalists (0: the best "
                        "candidate on the objective's seeds)")
    o.add_argument("--start", metavar="FILE",
                   help="start from this gait file's parameters (e.g. a shorter run's best)")
    o.add_argument("--seed", type=int, default=0)
    o.add_argument("--set", action="append", metavar="NAME=VALUE", help="env setting, repeatable")
    o.add_argument("--out", required=True, help="where to write the gait file (.json)")
    r = sub.add_parser("replay", help="evaluate a gait file")
    r.add_argument("file")
    add_wind_level_option(r)
    r.add_argument("--episodes", type=int, default=10)
    r.add_argument("--seed", type=int, default=10_000)
    r.add_argument("--set", action="append", metavar="NAME=VALUE",
                   help="env setting over the file's, repeatable (e.g. wind_direction_rad=3.1416)")
    args = ap.parse_args(argv)
    if args.command == "optimise":
        from gustwind.config import parse_settings

        try:
            env_kwargs = {"profile": args.profile, "reward": args.reward,
                          **parse_settings(args.set)}
        except ValueError as e:
            print(f"gaits optimise: {e}", file=sys.stderr)
            return 2
        start = GaitConfig()
        if args.start:
            try:
                start, _ = load(args.start)
            except (OSError, ValueError) as e:
                print(f"gaits optimise: --start: {e}", file=sys.stderr)
                return 2
        result = optimise(env_kwargs=env_kwargs, wind_level=args.wind_level, start=start,
                          episodes=args.episodes, generations=args.generations,
                          popsize=args.popsize, sigma0=args.sigma0, seed=args.seed,
                          validation_episodes=args.validation_episodes,
                          log=lambda line: print(line, flush=True))
        summary = replay_data(result, wind_level=args.wind_level)
        result["evaluation"] = {f"level{args.wind_level}": summary.verdict()}
        with open(args.out, "w") as fh:
            json.dump(result, fh, indent=2)
            fh.write("\n")
        print(json.dumps(summary.verdict()))
        return 0
    from gustwind.config import parse_settings

    try:
        summary = replay(args.file, wind_level=args.wind_level, episodes=args.episodes,
                         seed=args.seed, settings=parse_settings(args.set))
    except (OSError, ValueError) as e:
        print(f"gaits replay: {e}", file=sys.stderr)
        return 2
    for line in summary.lines():
        print(line)
    print(json.dumps(summary.verdict()))
    return 0


def replay_data(result: dict, *, wind_level: int, episodes: int = 10):
    """Evaluate an optimise() result before it is written (the same path as ``replay``)."""
    import os
    import tempfile

    with tempfile.NamedTemporaryFile("w", suffix=".json", delete=False) as fh:
        json.dump(result, fh)
    try:
        return replay(fh.name, wind_level=wind_level, episodes=episodes)
    finally:
        os.unlink(fh.name)


if __name__ == "__main__":
    sys.exit(main())
