"""Probe: how far the three policies of a trained start walk (issue 26, init_policy).

A run with ``policy_average_tau`` tests and keeps its averaged policy; the policy that
explores and learns is its online one. This runs, from a policy file exported
``--with-nets`` (or a checkpoint folder), episodes with (a) the averaged deterministic
policy, (b) the online deterministic policy and (c) the online policy's exploration
(sampled actions), at one wind level in the file's own env settings, and prints each
episode's length in steps (400 = the whole 10 s).

    .venv/bin/python scripts/probe_online_policy.py \\
        docs/results/policies/crossq_head_wind_from_walker_seed0_61k.pt 0 --episodes 3
"""
from __future__ import annotations

import argparse
import contextlib
import os

import numpy as np
import torch

import algos.registry  # noqa: F401  (module classes for unpickling)
from gustrun.evaluate import (MODULE_SUBDIR, find_checkpoint, is_policy_file, module_policy,
                              online_policy, read_checkpoint_state, unpacked_nets)
from gustrun.schema import TrialEnvSpec
from gustwind.env import GustyBipedEnv


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("start", help="a policy file exported --with-nets, or a checkpoint / trial folder")
    p.add_argument("level", type=int, help="Beaufort wind level")
    p.add_argument("--episodes", type=int, default=3)
    p.add_argument("--seed", type=int, default=500, help="first episode seed")
    args = p.parse_args()

    from ray.rllib.core.columns import Columns
    from ray.rllib.core.rl_module.rl_module import RLModule

    with (unpacked_nets(args.start) if is_policy_file(args.start)
          else contextlib.nullcontext(find_checkpoint(args.start))) as folder:
        module = RLModule.from_checkpoint(os.path.join(folder, MODULE_SUBDIR))
        spec = read_checkpoint_state(folder)["spec"]
    module.eval()
    env = GustyBipedEnv(wind_level=args.level, **TrialEnvSpec.of_stored(spec).env_kwargs())
    torch.manual_seed(args.seed)  # the exploration's samples
    def explore(obs):
        with torch.no_grad():
            out = module.forward_exploration({Columns.OBS: torch.as_tensor(obs[None], dtype=torch.float32)})
            dist = module.get_exploration_action_dist_cls()
            return np.clip(dist.from_logits(out[Columns.ACTION_DIST_INPUTS]).sample()[0].numpy(), -1, 1)

    for mode in ("averaged", "online", "exploration"):
        with (contextlib.nullcontext() if mode == "averaged" else online_policy(module)):
            act = explore if mode == "exploration" else module_policy(module)
            lengths = []
            for episode in range(args.episodes):
                obs, _ = env.reset(seed=args.seed + episode)
                done, steps = False, 0
                while not done:
                    obs, _, terminated, truncated, _ = env.step(act(obs))
                    steps += 1
                    done = terminated or truncated
                lengths.append(steps)
        print(f"{mode:12s} episode lengths (steps): {lengths}", flush=True)
    env.close()


if __name__ == "__main__":
    main()
