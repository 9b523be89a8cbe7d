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

How it runs cheaply in PyBullet: the speed-dependent part is the joint's viscous damping,
which PyBullet applies implicitly inside every substep (changeDynamics jointDamping, no
Python). The voltage part is a constant torque per control step, delivered by a PyBullet
VELOCITY_CONTROL motor with an unreachable target speed and max force |torque|: it always
pushes with exactly that force, and unlike TORQUE_CONTROL (cleared after every
stepSimulation) it persists across substeps, so the env sets it once per control step.

Coulomb friction f (RobotConfig.joint_friction_nm, default 0) uses the same motor: commands
weaker than f become a motor that holds the joint still with at most f (static friction);
stronger ones lose f. This is an approximation (friction only acts as a brake when the
command is below it).
"""
from __future__ import annotations

import numpy as np

from gustwind.config import ActuatorConfig

#: Target speed of the constant-torque motor, rad/s: far beyond any reachable joint speed,
#: so the velocity motor always saturates at its force limit.
UNREACHABLE_SPEED_RAD_S = 1.0e4


class Actuators:
    """Maps normalised actions to PyBullet motor settings and joint damping."""

    def __init__(self, config: ActuatorConfig, passive_damping_nms_per_rad: float = 0.0,
                 friction_nm: float = 0.0):
        self.max_torque_nm = float(config.max_torque_nm)
        self.no_load_speed_rad_s = float(config.no_load_speed_rad_s)
        self.friction_nm = float(friction_nm)
        #: Back-EMF damping of the linear torque-speed curve, N m s/rad.
        self.back_emf_damping_nms_per_rad = self.max_torque_nm / self.no_load_speed_rad_s
        #: Total viscous damping each joint gets in PyBullet, N m s/rad.
        self.joint_damping_nms_per_rad = (self.back_emf_damping_nms_per_rad
                                          + float(passive_damping_nms_per_rad))

    @property
    def peak_power_w(self) -> float:
        """Largest mechanical power one joint can deliver, W (at half the no-load speed)."""
        return self.max_torque_nm * self.no_load_speed_rad_s / 4.0

    def delivered_torque_nm(self, action: np.ndarray, speed_rad_s: np.ndarray) -> np.ndarray:
        """Torque the motor delivers for ``action`` at ``speed_rad_s`` (no friction), N m."""
        return (self.max_torque_nm * np.asarray(action)
                - self.back_emf_damping_nms_per_rad * np.asarray(speed_rad_s))

    def motor_settings(self, action: np.ndarray):
        """(target velocities rad/s, max forces N m) for setJointMotorControlArray."""
        command = self.max_torque_nm * action
        magnitude = np.abs(command) - self.friction_nm
        drive = magnitude > 0.0
        targets = np.where(drive, np.sign(command) * UNREACHABLE_SPEED_RAD_S, 0.0)
        forces = np.where(drive, magnitude, self.friction_nm)
        return targets, forces
