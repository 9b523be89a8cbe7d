"""The reference learner (issue 11): Stable-Baselines3's TD3 on GustyBiped, the yardstick for
our own DDPG and the check that a profile change keeps walking learnable. Not a test.

    nice -n 19 .venv/bin/python benchmarks/reference_learner.py --profile mathworks \
        --steps 225000 [--seed 0] [--wind-level 3] [--set joint_accel_unit_rad_s2=300] \
        [--save /work/runs/td3_mathworks.zip]

Needs the ``bench`` extra (``pip install -e '.[bench]'``: stable-baselines3). Settings are
those of the TD3 that walked here first (reference facts, Peers): 400-300 nets, batch 100,
lr 7e-4, gamma 0.98, Gaussian action noise 0.1, 5,000 uniform warm-up steps, one update per
env step, policy delay 2, target noise 0.2 clipped at 0.5, one torch thread.

Every ``--every`` env steps it prints a row over the training episodes that ended in that
window: episodes, mean length, mean distance, mean alternating steps, how many survived the
10 s, mean return, and env steps per second. At the end the deterministic policy runs 10
seeded episodes (seeds 10000-10009) through ``gustrun.evaluate.evaluate_policy`` and the last
line printed is that verdict as JSON (walked_fraction, survived_fraction, distance, speed,
return).
"""
from __future__ import annotations

import argparse
import json
import time

import numpy as np

from gustwind.config import add_wind_level_option


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--profile", default="mathworks")
    add_wind_level_option(ap)
    ap.add_argument("--reward", default="reshaped")
    ap.add_argument("--steps", type=int, default=225_000)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--every", type=int, default=10_000)
    ap.add_argument("--eval-episodes", type=int, default=10)
    ap.add_argument("--set", action="append", metavar="NAME=VALUE",
                    help="an env setting (gustwind.config field), repeatable")
    ap.add_argument("--save", help="save the trained SB3 model here (.zip)")
    args = ap.parse_args(argv)

    import torch
    from stable_baselines3 import TD3
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.noise import NormalActionNoise

    from gustrun.evaluate import evaluate_policy
    from gustwind import info_keys as K
    from gustwind.env import GustyBipedEnv

    torch.set_num_threads(1)
    from gustwind.config import parse_settings

    try:
        env_kwargs = {"profile": args.profile, "reward": args.reward, **parse_settings(args.set)}
    except ValueError as e:
        raise SystemExit(str(e)) from None
    env = GustyBipedEnv(wind_level=args.wind_level, **env_kwargs)
    max_steps = env.max_episode_steps

    class Progress(BaseCallback):
        def __init__(self):
            super().__init__()
            self.window, self.t0, self.last = [], time.perf_counter(), 0
            self.ep_return = 0.0

        def _on_step(self) -> bool:
            self.ep_return += float(self.locals["rewards"][0])
            if self.locals["dones"][0]:
                info = self.locals["infos"][0]
                self.window.append((info[K.STEP], info[K.DISTANCE_M],
                                    info[K.EPISODE_ALTERNATING_STEPS],
                                    info[K.STEP] >= max_steps and not info[K.FELL], self.ep_return))
                self.ep_return = 0.0
            if self.num_timesteps - self.last >= args.every:
                rate = (self.num_timesteps - self.last) / (time.perf_counter() - self.t0)
                w = np.array(self.window, dtype=float) if self.window else np.zeros((0, 5))
                m = (lambda i: w[:, i].mean()) if len(w) else (lambda i: float("nan"))
                print(f"steps {self.num_timesteps:>7}  episodes {len(w):>4}  length {m(0):6.1f}  "
                      f"distance {m(1):6.2f} m  alt steps {m(2):5.1f}  survived "
                      f"{int(w[:, 3].sum()) if len(w) else 0:>3}  return {m(4):7.2f}  "
                      f"{rate:5.1f} env steps/s", flush=True)
                self.window, self.t0, self.last = [], time.perf_counter(), self.num_timesteps
            return True

    n_act = env.action_space.shape[0]
    model = TD3(
        "MlpPolicy", env, learning_rate=7e-4, buffer_size=1_000_000, learning_starts=5_000,
        batch_size=100, gamma=0.98, train_freq=1, gradient_steps=1, policy_delay=2,
        target_policy_noise=0.2, target_noise_clip=0.5,
        action_noise=NormalActionNoise(np.zeros(n_act), 0.1 * np.ones(n_act)),
        policy_kwargs={"net_arch": [400, 300]}, seed=args.seed, verbose=0, device="cpu",
    )
    print(f"reference TD3 on profile={args.profile} level={args.wind_level} env={env_kwargs} "
          f"seed={args.seed}", flush=True)
    model.learn(total_timesteps=args.steps, callback=Progress())
    if args.save:
        model.save(args.save)
    env.close()

    def policy(obs):
        return model.predict(obs, deterministic=True)[0]

    summary = evaluate_policy(policy, env_kwargs, wind_level=args.wind_level,
                              episodes=args.eval_episodes)
    for line in summary.lines():
        print(line)
    verdict = {"profile": args.profile, "env_steps": args.steps, **summary.verdict()}
    print(json.dumps(verdict))
    return verdict


if __name__ == "__main__":
    main()
