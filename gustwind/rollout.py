"""One home for running a policy on the env and judging its episodes: the one episode loop
(:func:`run_episode`, used by evaluation, the scripted and optimised gaits and the video), the
stable-walking verdict (:func:`walks`, :data:`WALKING`), the per-episode summary and the
evaluation rollout.

:func:`evaluate_policy` runs seeded deterministic episodes of any callable ``obs -> action``
(with an optional ``reset()`` called at each episode start, as a scripted gait has) and
measures, per episode, what tells walking from standing, hopping, leaping or diving: distance,
survival, the share of steps with a foot on the ground, alternating steps, mean forward speed
and the largest lateral offset. ``gustrun.evaluate`` (checkpoints, exported policies),
``gustwind.gaits`` and the reference learner all go through it. numpy only (no training stack).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable, Optional, Sequence

import numpy as np

from gustwind import info_keys as K
from gustwind.config import GRAVITY_MPS2


@dataclass
class Episode:
    """What one episode of :func:`run_episode` gave."""

    seed: Optional[int]
    steps: int = 0
    """Control steps taken."""
    total_return: float = 0.0
    info: dict = field(default_factory=dict)
    """The env's info at the last step (distance, fall, gait counters, termination reason)."""
    max_abs_y_m: float = 0.0
    """The largest lateral offset from the path over the episode, m."""
    reward_terms: dict = field(default_factory=dict)
    """Each weighted reward term summed over the episode (``reward/<name>`` infos)."""


def run_episode(env, policy: Callable[[np.ndarray], np.ndarray], *, seed: Optional[int] = None,
                max_steps: Optional[int] = None,
                on_step: Optional[Callable[[np.ndarray, dict], None]] = None) -> Episode:
    """One episode of ``policy`` (obs -> action; its ``reset()``, if it has one, is called
    first, as a scripted gait's) on ``env`` from ``env.reset(seed=seed)``, until it
    terminates, truncates or takes ``max_steps``. ``on_step(obs, info)`` is called after the
    reset and after every step (a video writer's hook)."""
    obs, info = env.reset(seed=seed)
    if hasattr(policy, "reset"):
        policy.reset()
    if on_step is not None:
        on_step(obs, info)
    out = Episode(seed=seed)
    done = False
    while not done and (max_steps is None or out.steps < max_steps):
        obs, reward, terminated, truncated, info = env.step(policy(obs))
        out.total_return += float(reward)
        out.steps += 1
        out.max_abs_y_m = max(out.max_abs_y_m, abs(float(info.get(K.LATERAL_DEVIATION_M, 0.0))))
        for key, value in info.items():
            if key.startswith(K.REWARD_TERM_PREFIX):
                name = key[len(K.REWARD_TERM_PREFIX):]
                out.reward_terms[name] = out.reward_terms.get(name, 0.0) + float(value)
        if on_step is not None:
            on_step(obs, info)
        done = terminated or truncated
    out.info = info
    return out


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

    def add(self, facts: EpisodeFacts) -> None:
        self.distances_m.append(facts.distance_m)
        self.returns.append(facts.total_return)
        self.lengths.append(facts.steps)
        self.fell.append(facts.fell)
        self.speeds_mps.append(facts.speed_mps)
        self.ground_shares.append(facts.ground_share)
        self.alternating_steps.append(facts.alternating_steps)
        self.max_abs_y_m.append(facts.max_abs_y_m)
        self.walking.append(facts.walking)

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


@dataclass(frozen=True)
class EpisodeFacts:
    """One evaluation episode as :class:`EvaluationSummary` counts it (plain numbers, so an
    episode run in another process comes back as it would have here)."""

    distance_m: float
    total_return: float
    steps: int
    fell: bool
    speed_mps: float
    ground_share: float
    alternating_steps: int
    max_abs_y_m: float
    walking: bool


def judged_episode(env, policy: Callable[[np.ndarray], np.ndarray], seed: int) -> EpisodeFacts:
    """Run one seeded episode of ``policy`` on ``env`` and judge it (:func:`walks`)."""
    episode = run_episode(env, policy, seed=seed)
    info, steps = episode.info, episode.steps
    distance = float(info.get(K.DISTANCE_M, 0.0))
    fell = bool(info.get(K.FELL, False))
    speed = distance / (steps * env.config.physics.control_period_s)
    ground = 1.0 - float(info.get(K.EPISODE_FLIGHT_FRACTION, 0.0))
    alternating = int(info.get(K.EPISODE_ALTERNATING_STEPS, 0))
    return EpisodeFacts(
        distance_m=distance, total_return=float(episode.total_return), steps=int(steps),
        fell=fell, speed_mps=speed, ground_share=ground, alternating_steps=alternating,
        max_abs_y_m=float(episode.max_abs_y_m),
        walking=walks(fell=fell, ground_share=ground, alternating_steps=alternating,
                      speed_mps=speed, max_abs_y_m=episode.max_abs_y_m,
                      leg_length_m=env.config.robot.leg_length_m))


def evaluate_policy(
    policy: Callable[[np.ndarray], np.ndarray],
    env_kwargs: dict,
    *,
    wind_level: int,
    episodes: int = 10,
    seed: int = 10_000,
    stop_below: Optional[float] = None,
    helpers: Sequence[Callable[[int], Callable[[], EpisodeFacts]]] = (),
) -> EvaluationSummary:
    """Run ``episodes`` seeded episodes of ``policy`` (obs -> action) on a GustyBipedEnv made
    with ``env_kwargs`` at ``wind_level``: the one evaluation rollout (checkpoints, exported
    policies, the reference learner and the optimised gaits all go through it).

    ``stop_below`` (a share in (0, 1]): stop as soon as the share of the ``episodes`` that
    walk can no longer reach it, i.e. after more than ``episodes * (1 - stop_below)`` episodes
    that do not walk (0.8 of 10: at the third); the summary then holds only the episodes run.
    A policy that reaches the share always runs every episode, so whether it reaches it is
    decided exactly as without the stop.

    ``helpers`` run episodes elsewhere at the same time (another process: the checkpoint
    tests' ``checkpoint.test_workers``): each is ``start(seed)``, which begins the episode of
    that seed with the same policy, env and wind level and returns a function that waits for
    its :class:`EpisodeFacts`. Episodes then go in rounds, episode i here and i+1, ... on the
    helpers; they are counted in seed order and the stop applies as above, so the summary is
    the one this process alone would give (the rest of a stopped round is dropped)."""
    from gustwind.env import GustyBipedEnv

    env = GustyBipedEnv(wind_level=int(wind_level), **env_kwargs)
    summary = EvaluationSummary(wind_level=int(wind_level))
    # Episodes that may fail to walk with the share still reachable (tolerance: 0.8 x 10).
    allowed_misses = (math.inf if stop_below is None
                      else math.floor(episodes * (1.0 - float(stop_below)) + 1e-9))
    try:
        first = 0
        while first < episodes:
            seeds = range(seed + first, seed + min(episodes, first + 1 + len(helpers)))
            waits = [start(s) for start, s in zip(helpers, seeds[1:])]
            round_facts = [judged_episode(env, policy, seeds[0])] + [wait() for wait in waits]
            first += len(seeds)
            for facts in round_facts:
                summary.add(facts)
                if len(summary.walking) - sum(summary.walking) > allowed_misses:
                    return summary
    finally:
        env.close()
    return summary
