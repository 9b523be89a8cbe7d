"""How long the scripted (no-learning) gait stays up at several wind levels.

    .venv/bin/python scripts/sanity_gait.py [--wind-level 0 3 5 6] [--episodes 10] [--seed 0]

Prints one line per level: mean and min survival time (s, 10 s is the whole episode), how
the episodes ended, distance walked and alternating steps. See gustwind/sanity.py.
"""
import argparse
import collections
import statistics

from gustwind.sanity import survival
from gustwind.config import add_wind_level_option


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_wind_level_option(parser, nargs="+", default=[0, 3, 5, 6], help="Beaufort levels")
    parser.add_argument("--episodes", type=int, default=10)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    print(f"scripted gait, {args.episodes} episodes per level, seeds {args.seed}.."
          f"{args.seed + args.episodes - 1}")
    print("level  mean_survival_s  min_s  full_10s  ends                         "
          "mean_distance_m  mean_alt_steps")
    for level in args.wind_level:
        # The hand-tuned gait and its recorded figures are geared's (the default then).
        results = survival(level, episodes=args.episodes, seed=args.seed, profile="geared")
        times = [r["survived_s"] for r in results]
        ends = collections.Counter(r["end"] for r in results)
        full = sum(t >= 10.0 - 1e-9 for t in times)
        print(f"{level:5d}  {statistics.mean(times):15.2f}  {min(times):5.2f}  "
              f"{full:4d}/{len(times):<3d}  {dict(ends)!s:27s}  "
              f"{statistics.mean(r['distance_m'] for r in results):15.3f}  "
              f"{statistics.mean(r['alternating_steps'] for r in results):14.1f}", flush=True)


if __name__ == "__main__":
    main()
