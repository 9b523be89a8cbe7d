"""The joint motor model: a voltage-driven DC gearmotor (stall torque, linear torque-speed curve).

Why: on a 0.24 kg robot a 3 N m ideal torque source can throw the body into the air (issue 2's
probe learned to bound, airborne 80 percent of the time). A geared DC motor cannot: the action
sets the motor voltage, and the torque it delivers falls linearly with speed,

    torque = max_torque_nm * action - (max_torque_nm / no_load_speed_rad_s) * joint_speed,

from the stall torque at rest to zero at the no-load speed (back-EMF). The curve caps the
mechanical power at max_torque_nm * no_load_speed_rad_s / 4 per joint (1.1 W by default) and
the joint speed at the no-load speed. It also damps every joint with b = stall / no-load
speed, which is what makes a 40 Hz policy stable on links of 5e-5 kg m^2: the joint speed
settles to (torque command) / b within ~2 ms, so the joint behaves like a speed-commanded one
(MathWorks' model does the same with its 1 N m s/rad joint damping).

How it runs in PyBullet, stably and cheaply: each joint's motor is a PyBullet VELOCITY_CONTROL
motor (a constraint, solved implicitly) whose target speed is the curve's free-running speed
action x no_load_speed and whose force limit is the curve's torque at the joint's present
speed, |max_torque x action - b x speed|. Below the target it pushes with the curve's torque;
it can never overshoot the free-running speed. (Applying b x speed as explicit damping is
unstable: with 5e-5 kg m^2 links at 800 Hz, b dt / I is ~1 and stance-leg joints chattered
at PyBullet's 100 rad/s clamp; PyBullet's joint damping is explicit.) The force limit is
re-evaluated every ``actuator_update_substeps`` substeps from the joint speeds then; the motor
settings persist across substeps (unlike TORQUE_CONTROL, which PyBullet clears after every
stepSimulation), so between updates Python does nothing but step.

Coulomb friction f (RobotConfig.joint_friction_nm, default 0) uses the same motor: where the
curve's torque is weaker than f the motor holds the joint still with at most f (static
friction); stronger torques lose f. This is an approximation.
"""
from __future__ import annotations

import numpy as np

from gustwind.config import ActuatorConfig


class Actuators:
    """Maps normalised actions and joint speeds to PyBullet velocity-motor settings."""

    def __init__(self, config: ActuatorConfig, friction_nm: float = 0.0):
        self.max_torque_nm = float(config.max_torque_nm)
        self.no_load_speed_rad_s = float(config.no_load_speed_rad_s)
        self.friction_nm = float(friction_nm)
        #: Back-EMF damping of the linear torque-speed curve, N m s/rad.
        self.back_emf_damping_nms_per_rad = self.max_torque_nm / self.no_load_speed_rad_s

    def free_speeds(self, action: np.ndarray) -> list:
        """The curve's free-running speeds action x no_load_speed (the motors' targets), rad/s."""
        return (np.asarray(action, dtype=float) * self.no_load_speed_rad_s).tolist()

    def force_limits(self, free_speeds: list, speeds) -> list:
        """The curve's torque magnitudes at ``speeds``, N m, as a list: the per-update hot
        path of the env, in plain Python on the caller's lists of 10 floats (cheaper than
        making numpy arrays of them: docs/env.md). Same as ``motor_settings`` without
        friction."""
        b = self.back_emf_damping_nms_per_rad
        return [b * abs(free - speed) for free, speed in zip(free_speeds, speeds)]

    def motor_settings(self, action: np.ndarray, speed_rad_s: np.ndarray):
        """(target velocities rad/s, max forces N m) for setJointMotorControlArray."""
        free_speed = action * self.no_load_speed_rad_s
        torque = np.abs(self.back_emf_damping_nms_per_rad * (free_speed - speed_rad_s))
        if self.friction_nm > 0.0:
            drive = torque > self.friction_nm
            return (np.where(drive, free_speed, 0.0),
                    np.where(drive, torque - self.friction_nm, self.friction_nm))
        return free_speed, torque
