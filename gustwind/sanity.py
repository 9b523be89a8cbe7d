"""A scripted gait (no learning): joint PD towards an open-loop stepping pattern.

It proves the robot is controllable with the chosen actuator limits: it stands, shifts its
weight from foot to foot with hip and ankle roll, lifts the unloaded foot by folding hip, knee
and ankle pitch, and swings it a little forward. Run ``python scripts/sanity_gait.py`` for
the survival times at several wind levels (docs/env.md lists measured figures).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from gustwind.env import OBS_FIELDS

# Joint indices within one leg (gustwind.urdf.JOINT_NAMES order); the right leg adds 5.
HIP_ROLL, HIP_PITCH, KNEE, ANKLE_PITCH, ANKLE_ROLL = range(5)


@dataclass(frozen=True)
class GaitConfig:
    """Settings of the scripted gait."""

    period_s: float = 0.6
    """Duration of one gait cycle (a step with each foot), s."""
    roll_amplitude_rad: float = 0.08
    """Hip roll amplitude that shifts the torso over the stance foot, rad."""
    lift_rad: float = 0.2
    """Extra hip/knee/ankle fold (knee gets twice this) that lifts the swing foot, rad."""
    stride_rad: float = 0.04
    """Hip pitch swing forward of the swing leg (and back of the stance leg), rad."""
    balance_speed_gain: float = 0.5
    """Ankle pitch target change per m/s of torso forward speed, rad/(m/s) (ankle strategy)."""
    balance_pitch_gain: float = 1.0
    """Ankle pitch target change per rad of torso pitch, rad/rad."""
    wind_lean_gain: float = 0.6
    """Hip roll (feet downwind, torso upwind) per newton of measured lateral wind, rad/N."""
    lateral_speed_gain: float = 0.3
    """Hip roll per m/s of lateral torso speed (step the feet under a sideways fall), rad/(m/s)."""
    torso_lean_rad: float = 0.0
    """Both hips flexed (and ankles the opposite way) by this, rad: leans the torso forward
    over the feet, which a faster gait needs."""
    stride_speed_gain: float = 0.0
    """Stride added per m/s of torso forward speed, rad/(m/s): a faster torso gets longer
    steps, the swing foot placed further ahead to catch it (Raibert's foot placement)."""
    kp_nm_per_rad: float = 1.5
    """Joint PD stiffness, N m/rad."""
    kd_nms_per_rad: float = 0.0
    """Joint PD damping, N m s/rad (the motor's back-EMF already damps)."""
    control_period_s: float = 0.025
    """Time per call (the env's control step), s."""


class ScriptedGait:
    """Callable policy obs -> action; call ``reset()`` at each episode start."""

    def __init__(self, nominal_joint_angles_rad: np.ndarray, max_torque_nm: float,
                 config: GaitConfig = GaitConfig()):
        self.nominal = np.asarray(nominal_joint_angles_rad, dtype=float)
        self.max_torque_nm = float(max_torque_nm)
        self.config = config
        self.t = 0.0

    def reset(self) -> None:
        self.t = 0.0

    def targets(self, t: float, extra_stride_rad: float = 0.0) -> np.ndarray:
        """Joint angle targets at time ``t``, rad (``extra_stride_rad`` on top of the stride)."""
        c = self.config
        q = self.nominal.copy()
        ramp = min(1.0, t / c.period_s)  # ease in over the first cycle
        phase = 2 * math.pi * t / c.period_s
        roll = ramp * c.roll_amplitude_rad * math.sin(phase)
        for leg in (0, 5):
            q[leg + HIP_ROLL] += roll
            q[leg + ANKLE_ROLL] -= roll
        # roll > 0 puts the feet to the left of the torso: the torso stands over the right
        # foot and the left foot is unloaded, so lift the left in the first half-cycle.
        lift_left = ramp * c.lift_rad * max(0.0, math.sin(phase))
        lift_right = ramp * c.lift_rad * max(0.0, -math.sin(phase))
        swing = ramp * (c.stride_rad + extra_stride_rad) * math.cos(phase)
        for leg in (0, 5):
            q[leg + HIP_PITCH] -= c.torso_lean_rad
            q[leg + ANKLE_PITCH] += c.torso_lean_rad
        for leg, lift, sign in ((0, lift_left, 1.0), (5, lift_right, -1.0)):
            # The swing leg's hip goes from back (+) to front (-) while it is lifted.
            q[leg + HIP_PITCH] += -lift + sign * swing
            q[leg + KNEE] += 2 * lift
            q[leg + ANKLE_PITCH] += -lift - sign * swing
        return q

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        c = self.config
        q = obs[OBS_FIELDS["joint_angles_rad"]]
        qd = obs[OBS_FIELDS["joint_velocities_rad_s"]]
        vx = float(obs[OBS_FIELDS["torso_velocity_mps"]][0])
        target = self.targets(self.t, c.stride_speed_gain * vx)
        pitch = float(obs[OBS_FIELDS["torso_roll_pitch_yaw_rad"]][1])
        balance = c.balance_speed_gain * vx + c.balance_pitch_gain * pitch
        target[ANKLE_PITCH] += balance
        target[5 + ANKLE_PITCH] += balance
        vy = float(obs[OBS_FIELDS["torso_velocity_mps"]][1])
        wind_y = float(obs[OBS_FIELDS["wind_force_n"]][1])
        lean = c.wind_lean_gain * wind_y + c.lateral_speed_gain * vy
        for leg in (0, 5):
            target[leg + HIP_ROLL] += lean
            target[leg + ANKLE_ROLL] -= lean
        torque = c.kp_nm_per_rad * (target - q) - c.kd_nms_per_rad * qd
        self.t += c.control_period_s
        return np.clip(torque / self.max_torque_nm, -1.0, 1.0).astype(np.float32)


def survival(level: int, episodes: int = 5, seed: int = 0, gait: GaitConfig = GaitConfig(),
             **env_overrides) -> list[dict]:
    """Run the scripted gait for ``episodes`` at wind ``level``; one summary dict each."""
    from gustwind import info_keys as K
    from gustwind.env import GustyBipedEnv
    from gustwind.rollout import run_episode

    env = GustyBipedEnv(wind_level=level, **env_overrides)
    policy = ScriptedGait(env.nominal_joint_angles_rad, env.config.actuator.max_torque_nm, gait)
    results = []
    try:
        for episode in range(episodes):
            ep = run_episode(env, policy, seed=seed + episode)
            info = ep.info
            results.append({
                "level": level, "seed": seed + episode,
                "survived_s": info[K.STEP] * env.control_period_s,
                "end": info[K.TERMINATION_REASON],
                "distance_m": info[K.DISTANCE_M],
                "lateral_m": info[K.LATERAL_DEVIATION_M],
                "alternating_steps": info[K.EPISODE_ALTERNATING_STEPS],
                "flight_fraction": info[K.EPISODE_FLIGHT_FRACTION],
                "return": ep.total_return,
                "reward_terms": ep.reward_terms,  # each weighted term summed over the episode
            })
    finally:
        env.close()
    return results
