"""The peer side by side (issue 27): sb3-contrib's CrossQ on GustyBiped, with checkpoint tests
as our trials run them, so that its first walk compares with ours. Not a test.

    nice -n 19 .venv/bin/python benchmarks/reference_crossq.py --steps 50000 --test-every 5000 \
        [--seed 0] [--wind-level 3] [--profile mathworks] [--critic-hiddens 1024 1024] \
        [--actor-hiddens 256 256] [--batch 256] [--learning-starts 100] [--stop-at-first-walk]

Needs the ``bench`` extra (``pip install -e '.[bench]'``: sb3-contrib). CrossQ runs at
sb3-contrib's defaults unless a flag says otherwise (critics 1024-1024, actor 256-256, batch
256, lr 1e-3, Adam betas (0.5, 0.999), policy delay 3, batch renorm momentum 0.01 with a 100k
warm-up, 100 uniform warm-up steps, one update per env step), on one torch thread.

Every ``--every`` env steps a progress row gives the training rate (env steps/s, the
tests' time left out). Every ``--test-every`` env steps training pauses and the deterministic policy runs
``--test-episodes`` seeded episodes through ``gustrun.evaluate.evaluate_policy`` at the
training wind, from seed 20000 on (the seeds of our trials' checkpoint tests,
``gustrun.trainable.CHECKPOINT_TEST_SEED``), stopping at the third that does not walk
(``--test-stop-below 0.8``, as experiments/fast_walk.yaml's tests). A row per test: env steps, training episodes,
training minutes (the tests' own time left out), how many episodes walked and survived,
distance, return. The first test at which at least 8 of 10 episodes walk (the report's
``WALKING_MARK``) is the first walk; the last line printed is the run as JSON: first walk
(env steps, episodes, minutes; null if none) and the share of the later tests that walk too.
"""
from __future__ import annotations

import argparse
import json
import time


def main(argv=None) -> dict:
    from gustwind.config import add_wind_level_option

    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--profile", default="mathworks")
    add_wind_level_option(ap)
    ap.add_argument("--reward", default="reshaped")
    ap.add_argument("--steps", type=int, default=50_000)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--test-every", type=int, default=5_000)
    ap.add_argument("--test-episodes", type=int, default=10)
    ap.add_argument("--every", type=int, default=500, help="a progress row every N env steps")
    ap.add_argument("--critic-hiddens", type=int, nargs="+", default=[1024, 1024])
    ap.add_argument("--actor-hiddens", type=int, nargs="+", default=[256, 256])
    ap.add_argument("--batch", type=int, default=256)
    ap.add_argument("--learning-starts", type=int, default=100)
    ap.add_argument("--stop-at-first-walk", action="store_true")
    ap.add_argument("--test-stop-below", type=float, default=0.8,
                    help="a test stops once this walking share is out of reach (0.8: at the "
                         "third episode that does not walk; checkpoint.test_stop_below); 0: never")
    ap.add_argument("--set", action="append", metavar="NAME=VALUE",
                    help="an env setting (gustwind.config field), repeatable")
    args = ap.parse_args(argv)
    if args.test_every < 1 or args.steps < 1:
        ap.error("--steps and --test-every must be >= 1")

    import torch
    from sb3_contrib import CrossQ
    from stable_baselines3.common.callbacks import BaseCallback

    from gustrun.evaluate import evaluate_policy
    from gustrun.report.tables import WALKING_MARK
    from gustrun.trainable import CHECKPOINT_TEST_SEED
    from gustwind.config import parse_settings
    from gustwind.env import GustyBipedEnv

    torch.set_num_threads(1)
    try:
        env_kwargs = {"profile": args.profile, "reward": args.reward, **parse_settings(args.set)}
    except ValueError as e:
        raise SystemExit(str(e)) from None
    env = GustyBipedEnv(wind_level=args.wind_level, **env_kwargs)

    class CheckpointTests(BaseCallback):
        def __init__(self):
            super().__init__()
            self.episodes = 0
            self.tests: list[dict] = []
            self.test_s = 0.0
            self.t0 = time.perf_counter()
            self.last_row = (0, self.t0, 0.0)  # env steps, clock, test seconds then

        def train_minutes(self) -> float:
            return (time.perf_counter() - self.t0 - self.test_s) / 60.0

        def _on_step(self) -> bool:
            self.episodes += int(sum(self.locals["dones"]))
            if self.num_timesteps % args.every == 0:
                steps, clock, tested = self.last_row
                now = time.perf_counter()
                rate = (self.num_timesteps - steps) / (now - clock - (self.test_s - tested))
                print(f"steps {self.num_timesteps:>7}  episodes {self.episodes:>5}  "
                      f"{rate:6.1f} env steps/s (training)", flush=True)
                self.last_row = (self.num_timesteps, now, self.test_s)
            if self.num_timesteps % args.test_every and self.num_timesteps != args.steps:
                return True
            minutes = self.train_minutes()
            started = time.perf_counter()
            summary = evaluate_policy(
                lambda obs: self.model.predict(obs, deterministic=True)[0], env_kwargs,
                wind_level=args.wind_level, episodes=args.test_episodes,
                seed=CHECKPOINT_TEST_SEED, stop_below=args.test_stop_below or None)
            self.test_s += time.perf_counter() - started
            row = {"env_steps": self.num_timesteps, "episodes": self.episodes,
                   "train_minutes": round(minutes, 2),
                   "walked": int(sum(summary.walking)), "survived": int(len(summary.fell) - sum(summary.fell)),
                   "distance_m_mean": round(summary.distance_mean_m, 3),
                   "return_mean": round(float(sum(summary.returns) / len(summary.returns)), 2)}
            self.tests.append(row)
            print(f"test at {row['env_steps']:>7} env steps  episodes {row['episodes']:>5}  "
                  f"{row['train_minutes']:6.2f} min  walked {row['walked']:>2}/{summary.episodes}"
                  f"  survived {row['survived']:>2}  distance {row['distance_m_mean']:6.2f} m  "
                  f"return {row['return_mean']:8.2f}", flush=True)
            row["test_episodes"] = summary.episodes  # fewer when the test stopped early
            walked = row["walked"] >= WALKING_MARK * args.test_episodes - 1e-9
            return not (walked and args.stop_at_first_walk)

    model = CrossQ(
        "MlpPolicy", env, learning_starts=args.learning_starts, batch_size=args.batch,
        policy_kwargs={"net_arch": {"pi": args.actor_hiddens, "qf": args.critic_hiddens}},
        seed=args.seed, verbose=0, device="cpu")
    print(f"sb3-contrib CrossQ on profile={args.profile} level={args.wind_level} env={env_kwargs} "
          f"seed={args.seed} critic {args.critic_hiddens} actor {args.actor_hiddens} "
          f"batch {args.batch} learning_starts {args.learning_starts}", flush=True)
    tests = CheckpointTests()
    model.learn(total_timesteps=args.steps, callback=tests)
    env.close()

    mark = WALKING_MARK * args.test_episodes - 1e-9
    hits = [i for i, t in enumerate(tests.tests) if t["walked"] >= mark]
    first = tests.tests[hits[0]] if hits else None
    later = tests.tests[hits[0] + 1:] if hits else []
    out = {
        "peer": "sb3-contrib CrossQ", "profile": args.profile, "wind_level": args.wind_level,
        "seed": args.seed, "env_steps": model.num_timesteps,
        "train_minutes": round(tests.train_minutes(), 2),
        "first_walk": None if first is None else {k: first[k] for k in
                                                   ("env_steps", "episodes", "train_minutes")},
        "later_tests_walking": (f"{sum(t['walked'] >= mark for t in later)}/{len(later)}"
                                if first is not None else None),
        "tests": tests.tests,
    }
    print(json.dumps(out))
    return out


if __name__ == "__main__":
    main()
