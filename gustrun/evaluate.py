"""The paper's test of a trained policy (section 3.2, Figure 12): distance walked in 10 s with
the deterministic policy, and how many of N seeded episodes it survives (no fall).

``gustwind evaluate CHECKPOINT --wind-level L [--episodes N] [--video out.mp4]`` and the
runner (after training, on each trial's best checkpoint) both call
:func:`evaluate_checkpoint`. The policy is the checkpoint's RLModule alone (no env runners,
no Ray): its deterministic action is the actor's output (DDPG) or the mode of its action
distribution (SAC, A3C), clipped to the action space. The env gets the trial's own reward and
env settings from the checkpoint's ``gustrun_trial.json``; only the wind level is chosen here.

Beside distance and survival it measures what tells walking from standing, hopping, leaping
or diving (issue 7's "stable walking"), per episode: the share of steps with at least one
foot on the ground, alternating steps, mean forward speed and the largest lateral offset;
:func:`walks` is the verdict and :data:`WALKING` its thresholds.
"""
from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from typing import Callable, Optional

import numpy as np

#: Where RLlib's Algorithm.save_to_path puts the (single-agent) RLModule.
MODULE_SUBDIR = os.path.join("learner_group", "learner", "rl_module", "default_policy")
STATE_FILE = "gustrun_trial.json"


@dataclass(frozen=True)
class WalkingCriteria:
    """Issue 7's test of "stable walking" for one deterministic episode."""

    min_ground_share: float = 0.9
    """At least one foot on the ground in at least this share of the control steps."""
    min_alternating_steps: int = 3
    """Feet alternating: at least this many lone touch-downs of the other foot (L, R, L, R = 3)."""
    min_speed_mps: float = 0.05
    """Mean forward speed over the episode above this, m/s (it moves, it does not stand)."""
    max_froude: float = 0.5
    """Mean speed at most sqrt(max_froude g L), L the leg length: walking gives way to running
    near Froude number v^2 / (g L) = 0.5 (about 1.0 m/s for the 0.21 m leg)."""
    max_abs_y_m: float = 0.5
    """Never more than this far off the path, m."""

    def max_speed_mps(self, leg_length_m: float) -> float:
        from gustwind.config import GRAVITY_MPS2

        return float(np.sqrt(self.max_froude * GRAVITY_MPS2 * leg_length_m))


WALKING = WalkingCriteria()


def walks(*, fell: bool, ground_share: float, alternating_steps: int, speed_mps: float,
          max_abs_y_m: float, leg_length_m: float, criteria: WalkingCriteria = WALKING) -> bool:
    """Whether one episode is stable walking: survives the 10 s, keeps a foot down, alternates
    its feet, moves forward at a walking speed and stays near the path."""
    return (not fell and ground_share >= criteria.min_ground_share
            and alternating_steps >= criteria.min_alternating_steps
            and criteria.min_speed_mps < speed_mps <= criteria.max_speed_mps(leg_length_m)
            and max_abs_y_m <= criteria.max_abs_y_m)


class CheckpointError(ValueError):
    """The path is not a usable checkpoint; the message says what was expected."""


@dataclass
class EvaluationSummary:
    """Outcome of N deterministic evaluation episodes."""

    wind_level: int
    distances_m: list[float] = field(default_factory=list)
    returns: list[float] = field(default_factory=list)
    lengths: list[int] = field(default_factory=list)
    fell: list[bool] = field(default_factory=list)
    speeds_mps: list[float] = field(default_factory=list)
    ground_shares: list[float] = field(default_factory=list)
    alternating_steps: list[int] = field(default_factory=list)
    max_abs_y_m: list[float] = field(default_factory=list)
    walking: list[bool] = field(default_factory=list)

    @property
    def episodes(self) -> int:
        return len(self.distances_m)

    @property
    def distance_mean_m(self) -> float:
        return float(np.mean(self.distances_m)) if self.distances_m else float("nan")

    @property
    def distance_std_m(self) -> float:
        return float(np.std(self.distances_m)) if self.distances_m else float("nan")

    @property
    def survival_rate(self) -> float:
        return 1.0 - float(np.mean(self.fell)) if self.fell else float("nan")

    @property
    def walking_rate(self) -> float:
        return float(np.mean(self.walking)) if self.walking else float("nan")

    def metrics(self, prefix: str = "eval/") -> dict[str, float]:
        """The MLflow metrics of this evaluation (``eval/`` prefix by default)."""
        mean = lambda xs: float(np.mean(xs)) if xs else float("nan")  # noqa: E731
        return {
            f"{prefix}distance_m_mean": self.distance_mean_m,
            f"{prefix}distance_m_std": self.distance_std_m,
            f"{prefix}survival_rate": self.survival_rate,
            f"{prefix}return_mean": mean(self.returns),
            f"{prefix}length_mean": mean(self.lengths),
            f"{prefix}episodes": float(self.episodes),
            f"{prefix}speed_mps_mean": mean(self.speeds_mps),
            f"{prefix}ground_share_mean": mean(self.ground_shares),
            f"{prefix}alternating_steps_mean": mean(self.alternating_steps),
            f"{prefix}max_abs_y_m_mean": mean(self.max_abs_y_m),
            f"{prefix}walking_rate": self.walking_rate,
        }

    def verdict(self) -> dict:
        """The summary as plain JSON-able data (the last line that tools print)."""
        mean = lambda xs: float(np.mean(xs)) if xs else float("nan")  # noqa: E731
        return {
            "wind_level": self.wind_level,
            "episodes": self.episodes,
            "walked_fraction": self.walking_rate,
            "survived_fraction": self.survival_rate,
            "distance_m_mean": self.distance_mean_m,
            "speed_mps_mean": mean(self.speeds_mps),
            "return_mean": mean(self.returns),
            "length_mean": mean(self.lengths),
            "alternating_steps_mean": mean(self.alternating_steps),
            "ground_share_mean": mean(self.ground_shares),
        }

    def lines(self) -> list[str]:
        out = [f"{'episode':>7}  {'distance (m)':>12}  {'steps':>5}  {'return':>8}  fell  "
               f"{'speed':>6}  {'ground':>6}  {'alt':>3}  {'max|y|':>6}  walks"]
        for i in range(self.episodes):
            out.append(f"{i:>7}  {self.distances_m[i]:>12.3f}  {self.lengths[i]:>5}  "
                       f"{self.returns[i]:>8.2f}  {'yes ' if self.fell[i] else 'no  '}  "
                       f"{self.speeds_mps[i]:>6.3f}  {self.ground_shares[i]:>6.2f}  "
                       f"{self.alternating_steps[i]:>3}  {self.max_abs_y_m[i]:>6.3f}  "
                       f"{'yes' if self.walking[i] else 'no'}")
        out.append(f"wind level {self.wind_level}: distance in 10 s {self.distance_mean_m:.3f} "
                   f"+- {self.distance_std_m:.3f} m, survival {self.survival_rate:.0%}, "
                   f"stable walking {self.walking_rate:.0%} of {self.episodes} episodes")
        return out


def find_checkpoint(path: str) -> str:
    """``path`` itself if it is a checkpoint, else its best checkpoint_* (trial directory)."""
    if not os.path.exists(path):
        raise CheckpointError(f"checkpoint {path}: no such file or directory")
    if os.path.isdir(os.path.join(path, MODULE_SUBDIR)):
        return path
    candidates = []
    if os.path.isdir(path):
        for name in sorted(os.listdir(path)):
            sub = os.path.join(path, name)
            if name.startswith("checkpoint_") and os.path.isdir(os.path.join(sub, MODULE_SUBDIR)):
                score = _read_state(sub).get("score")
                candidates.append((score if score is not None else float("-inf"), name, sub))
    if not candidates:
        raise CheckpointError(f"checkpoint {path}: not an RLlib checkpoint (no {MODULE_SUBDIR}) "
                              f"and no checkpoint_* inside; give a trial's checkpoint directory")
    return max(candidates)[2]


def _read_state(checkpoint: str) -> dict:
    try:
        with open(os.path.join(checkpoint, STATE_FILE)) as f:
            return json.load(f)
    except (OSError, ValueError):
        return {}


def load_policy(checkpoint: str) -> tuple[Callable[[np.ndarray], np.ndarray], dict]:
    """A deterministic obs -> action callable from the checkpoint, and the trial spec (or {})."""
    import torch
    from ray.rllib.core.columns import Columns
    from ray.rllib.core.rl_module.rl_module import RLModule

    # Importing the algorithms registers their classes for unpickling the module spec.
    import algos.registry  # noqa: F401

    module = RLModule.from_checkpoint(os.path.join(checkpoint, MODULE_SUBDIR))
    module.eval()
    dist_cls = None

    def policy(obs: np.ndarray) -> np.ndarray:
        nonlocal dist_cls
        with torch.no_grad():
            out = module.forward_inference({Columns.OBS: torch.as_tensor(obs[None], dtype=torch.float32)})
            if Columns.ACTIONS in out:
                action = out[Columns.ACTIONS]
            else:
                if dist_cls is None:
                    dist_cls = module.get_inference_action_dist_cls()
                dist = dist_cls.from_logits(out[Columns.ACTION_DIST_INPUTS]).to_deterministic()
                action = dist.sample()
        return np.clip(action[0].cpu().numpy().astype(np.float32), -1.0, 1.0)

    return policy, _read_state(checkpoint).get("spec", {})


def evaluate_policy(
    policy: Callable[[np.ndarray], np.ndarray],
    env_kwargs: dict,
    *,
    wind_level: int,
    episodes: int = 10,
    seed: int = 10_000,
) -> EvaluationSummary:
    """Run ``episodes`` seeded episodes of ``policy`` (obs -> action) on a GustyBipedEnv made
    with ``env_kwargs`` at ``wind_level``: the one evaluation rollout (checkpoints, exported
    policies, the reference learner and the optimised gaits all go through it)."""
    from gustwind import info_keys as K
    from gustwind.env import GustyBipedEnv

    env = GustyBipedEnv(wind_level=int(wind_level), **env_kwargs)
    summary = EvaluationSummary(wind_level=int(wind_level))
    try:
        for i in range(episodes):
            obs, info = env.reset(seed=seed + i)
            total, steps, done, max_y = 0.0, 0, False, 0.0
            while not done:
                obs, r, terminated, truncated, info = env.step(policy(obs))
                total += float(r)
                steps += 1
                max_y = max(max_y, abs(float(info.get(K.LATERAL_DEVIATION_M, 0.0))))
                done = terminated or truncated
            distance = float(info.get(K.DISTANCE_M, 0.0))
            fell = bool(info.get(K.FELL, False))
            speed = distance / (steps * env.config.physics.control_period_s)
            ground = 1.0 - float(info.get(K.EPISODE_FLIGHT_FRACTION, 0.0))
            alternating = int(info.get(K.EPISODE_ALTERNATING_STEPS, 0))
            summary.distances_m.append(distance)
            summary.returns.append(total)
            summary.lengths.append(steps)
            summary.fell.append(fell)
            summary.speeds_mps.append(speed)
            summary.ground_shares.append(ground)
            summary.alternating_steps.append(alternating)
            summary.max_abs_y_m.append(max_y)
            summary.walking.append(walks(
                fell=fell, ground_share=ground, alternating_steps=alternating, speed_mps=speed,
                max_abs_y_m=max_y, leg_length_m=env.config.robot.leg_length_m))
    finally:
        env.close()
    return summary


def evaluate_checkpoint(
    path: str,
    *,
    wind_level: int,
    episodes: int = 10,
    seed: int = 10_000,
    video: Optional[str] = None,
    reward: Optional[str] = None,
) -> EvaluationSummary:
    """Run ``episodes`` seeded deterministic episodes (10 s each unless the robot falls)."""
    from gustwind import info_keys as K
    from gustwind.config import MAX_WIND_LEVEL

    # Input checks first: a bad path is one line, before PyBullet prints its banner.
    if not 0 <= int(wind_level) <= MAX_WIND_LEVEL:
        raise CheckpointError(f"--wind-level must be a Beaufort level 0..{MAX_WIND_LEVEL}, got {wind_level}")
    if episodes < 1:
        raise CheckpointError(f"--episodes must be >= 1, got {episodes}")
    checkpoint = find_checkpoint(path)
    from gustwind.env import GustyBipedEnv
    policy, spec = load_policy(checkpoint)
    env_kwargs = dict(spec.get("env", {}).get("settings", {}))
    env_kwargs["reward"] = reward or spec.get("env", {}).get("reward", "reshaped")
    summary = evaluate_policy(policy, env_kwargs, wind_level=int(wind_level), episodes=episodes,
                              seed=seed)
    if video:
        from gustwind.video import record_episode

        venv = GustyBipedEnv(wind_level=int(wind_level), render_mode="rgb_array", **env_kwargs)
        try:
            record_episode(venv, policy, video, seed=seed)
        finally:
            venv.close()
    return summary
