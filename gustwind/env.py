"""GustyBipedEnv: the paper's 10-joint biped walking along +x in OU wind (PyBullet, Gymnasium).

Observation (44 float32, docs/env.md):
  [0]      torso y, lateral offset from the path, m
  [1]      torso z, height of the torso's centre of mass, m
  [2:5]    torso linear velocity vx, vy, vz (world frame), m/s
  [5:8]    torso roll, pitch, yaw, rad
  [8:11]   torso angular velocity (world frame), rad/s
  [11:21]  joint angles (gustwind.urdf.JOINT_NAMES order), rad
  [21:31]  joint velocities, rad/s
  [31:41]  previous action (the one just applied), in [-1, 1]
  [41:44]  measured wind force on the torso (world frame), N
Action (10 float32 in [-1, 1]): commanded joint torques / max_torque_nm, same joint order.
"""
from __future__ import annotations

import dataclasses
import math

import gymnasium as gym
import numpy as np


def _import_pybullet_quietly():
    """PyBullet's C module prints "pybullet build time: ..." to stderr on import; keep it off
    the console (it says nothing a user needs). An import error still raises (after the
    streams are back). Falls back to a plain import where stderr has no file descriptor."""
    import os
    import sys

    try:
        fd = sys.stderr.fileno()
    except (AttributeError, OSError, ValueError):
        import pybullet
        return pybullet
    sys.stderr.flush()
    saved = os.dup(fd)
    try:
        with open(os.devnull, "w") as devnull:
            os.dup2(devnull.fileno(), fd)
            import pybullet
    finally:
        os.dup2(saved, fd)
        os.close(saved)
    return pybullet


p = _import_pybullet_quietly()
from gymnasium.envs.registration import EnvSpec

from gustwind import ENV_ID
from gustwind import info_keys as K
from gustwind.actuator import Actuators
from gustwind.config import (CURRICULUM_SETTINGS, DEFAULT_WIND_LEVEL, EnvConfig, check_wind_level,
                             make_config, validate_config)
from gustwind.gait import GaitTracker
from gustwind.urdf import FOOT_LINK_NAMES, JOINT_NAMES, LINK_NAMES, write_urdf
from gustwind.wind import WindModel

OBS_DIM = 44
N_JOINTS = len(JOINT_NAMES)

#: Observation slices, by field (docs/env.md documents each).
OBS_FIELDS = {
    "torso_y_m": slice(0, 1),
    "torso_z_m": slice(1, 2),
    "torso_velocity_mps": slice(2, 5),
    "torso_roll_pitch_yaw_rad": slice(5, 8),
    "torso_angular_velocity_rad_s": slice(8, 11),
    "joint_angles_rad": slice(11, 21),
    "joint_velocities_rad_s": slice(21, 31),
    "previous_action": slice(31, 41),
    "wind_force_n": slice(41, 44),
}

#: Observation bounds per field (the observation is clipped to them): far beyond what a live
#: episode reaches, so they only guard learners against a numerical blow-up.
_FIELD_BOUNDS = {
    "torso_y_m": 10.0, "torso_z_m": 10.0, "torso_velocity_mps": 50.0,
    "torso_roll_pitch_yaw_rad": math.pi, "torso_angular_velocity_rad_s": 500.0,
    "joint_angles_rad": math.pi, "joint_velocities_rad_s": 500.0, "previous_action": 1.0,
    "wind_force_n": 50.0,
}
OBS_BOUND = np.zeros(OBS_DIM, np.float32)
for _name, _slice in OBS_FIELDS.items():
    OBS_BOUND[_slice] = _FIELD_BOUNDS[_name]

#: The reward terms of each reward, with the RewardConfig field holding each term's weight.
REWARD_TERMS = {
    "standard": (
        ("forward_velocity", "std_forward_velocity"),
        ("lateral_deviation", "std_lateral_deviation"),
        ("vertical_offset", "std_vertical_offset"),
        ("alive", "std_alive"),
        ("action", "std_action"),
    ),
    "standard_10joint": (
        ("forward_velocity", "std10_forward_velocity"),
        ("lateral_deviation", "std10_lateral_deviation"),
        ("vertical_offset", "std10_vertical_offset"),
        ("alive", "std10_alive"),
        ("action", "std10_action"),
    ),
    "reshaped": (
        ("forward_velocity", "rs_forward_velocity"),
        ("vertical_displacement", "rs_vertical_displacement"),
        ("action", "rs_action"),
        ("lateral_deviation", "rs_lateral_deviation"),
        ("joint_acceleration", "rs_joint_acceleration"),
        ("alive", "rs_alive"),
        ("feet_air_time", "rs_feet_air_time"),
    ),
}
#: Terms beyond the paper's rewards: in the reward (and its info) only at a non-zero weight.
OPTIONAL_TERMS = frozenset({"feet_air_time"})


class GustyBipedEnv(gym.Env):
    """The biped in gusty wind. See the module docstring and docs/env.md.

    ``GustyBipedEnv(wind_level=DEFAULT_WIND_LEVEL, reward="reshaped", render_mode=None,
    **overrides)``; overrides are fields of :mod:`gustwind.config` by name, e.g.
    ``max_torque_nm=3.0``. The wind level lives in ``config`` (``wind_level`` reads it);
    :meth:`set_wind_level` is its one writer.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 40}

    def __init__(self, wind_level: int = DEFAULT_WIND_LEVEL, reward: str = EnvConfig.reward,
                 render_mode=None, **overrides):
        self.config: EnvConfig = make_config(wind_level=wind_level, reward=reward, **overrides)
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.render_mode = render_mode
        if self.spec is None:
            # Made directly, not through gymnasium.make: describe how to remake this env, so
            # tools (check_env, wrappers) can, as they can for gymnasium.make'd envs.
            self.spec = EnvSpec(id=ENV_ID, entry_point="gustwind.env:GustyBipedEnv",
                                kwargs=dict(wind_level=wind_level, reward=reward, **overrides))
        cfg = self.config
        self.reward_name = cfg.reward
        self.control_period_s = cfg.physics.control_period_s
        self.substeps = cfg.physics.substeps
        self.max_episode_steps = cfg.max_episode_steps
        self._actuators = Actuators(cfg.actuator, cfg.robot.joint_friction_nm)
        self._update_every = min(cfg.actuator.actuator_update_substeps, self.substeps)
        self._max_torque = cfg.actuator.max_torque_nm
        self._terms = tuple((name, getattr(cfg.rewards, weight))
                            for name, weight in REWARD_TERMS[cfg.reward]
                            if name not in OPTIONAL_TERMS or getattr(cfg.rewards, weight))
        self._term_keys = {name: K.REWARD_TERM_PREFIX + name for name, _ in self._terms}
        self.observation_space = gym.spaces.Box(-OBS_BOUND, OBS_BOUND, (OBS_DIM,), np.float32)
        self.action_space = gym.spaces.Box(-1.0, 1.0, (N_JOINTS,), np.float32)
        self._client = -1
        self._connect()
        self._wind = None
        self._episode_wind_level = self.wind_level

    # ------------------------------------------------------------------ physics set-up --
    def _connect(self) -> None:
        cfg = self.config
        self._client = p.connect(p.DIRECT)
        cid = self._client
        p.setGravity(0, 0, -cfg.physics.gravity_mps2, physicsClientId=cid)
        p.setPhysicsEngineParameter(fixedTimeStep=cfg.physics.physics_timestep_s,
                                    numSolverIterations=cfg.physics.solver_iterations,
                                    numSubSteps=0, deterministicOverlappingPairs=1,
                                    physicsClientId=cid)
        ground_shape = p.createCollisionShape(p.GEOM_PLANE, physicsClientId=cid)
        ground_visual = p.createVisualShape(p.GEOM_BOX, halfExtents=[50, 2, 0.0005],
                                            rgbaColor=[0.85, 0.85, 0.8, 1], physicsClientId=cid)
        self._ground = p.createMultiBody(0, ground_shape, ground_visual,
                                         basePosition=[0, 0, 0], physicsClientId=cid)
        p.changeDynamics(self._ground, -1, lateralFriction=cfg.robot.ground_lateral_friction,
                         physicsClientId=cid)
        self._robot = p.loadURDF(write_urdf(cfg.robot), [0, 0, 0.3],
                                 flags=p.URDF_USE_INERTIA_FROM_FILE, physicsClientId=cid)
        names = [p.getJointInfo(self._robot, j, physicsClientId=cid)[1].decode()
                 for j in range(p.getNumJoints(self._robot, physicsClientId=cid))]
        assert tuple(names) == JOINT_NAMES, names
        self._joints = list(range(N_JOINTS))
        self._feet = [LINK_NAMES.index(name) for name in FOOT_LINK_NAMES]
        for link in range(-1, N_JOINTS):
            # PyBullet's default 0.04 linear / angular velocity damping is a fake air drag;
            # the air here is the wind model, so it is switched off.
            p.changeDynamics(self._robot, link, lateralFriction=cfg.robot.ground_lateral_friction,
                             linearDamping=0.0, angularDamping=0.0, physicsClientId=cid)
        r = cfg.robot
        if r.contact_stiffness_npm > 0:
            # Soft ground: PyBullet turns the per-contact stiffness and damping into the
            # solver's ERP / CFM for every contact point of these links.
            for foot in self._feet:
                p.changeDynamics(self._robot, foot, contactStiffness=r.contact_stiffness_npm,
                                 contactDamping=r.contact_damping_nspm, physicsClientId=cid)
        self._angular_damping = r.torso_angular_damping_nmspr
        self._linear_damping = r.torso_linear_damping_nspm
        # Motors start off: no torque until the first action.
        p.setJointMotorControlArray(self._robot, self._joints, p.VELOCITY_CONTROL,
                                    targetVelocities=[0.0] * N_JOINTS, forces=[0.0] * N_JOINTS,
                                    physicsClientId=cid)
        e = cfg.episode
        if e.init_hip_height_m > 0:
            self._nominal_q = np.concatenate([self._leg_ik(0.0, 0.0, e.init_hip_height_m)] * 2)
        else:
            self._nominal_q = np.zeros(N_JOINTS)
            for leg in (0, 5):
                self._nominal_q[leg + 1] = e.init_hip_pitch_rad
                self._nominal_q[leg + 2] = e.init_knee_rad
                self._nominal_q[leg + 3] = e.init_ankle_pitch_rad
        hip_pitch, knee = self._nominal_q[1], self._nominal_q[2]
        # Torso height with the nominal crouch and flat feet on the ground (reset then puts
        # the lowest sole corner exactly on the ground).
        self._nominal_z = (r.torso_height_m / 2 - r.hip_height_above_torso_bottom_m
                           + r.thigh_length_m * math.cos(hip_pitch)
                           + r.shank_length_m * math.cos(hip_pitch + knee)
                           + r.foot_thickness_m)
        self._foot_corners = np.array(
            [[r.foot_forward_offset_m + sx * r.foot_length_m / 2, sy * r.foot_width_m / 2,
              -r.foot_thickness_m] for sx in (1, -1) for sy in (1, -1)])
        p.resetBasePositionAndOrientation(self._robot, [0, 0, self._nominal_z], [0, 0, 0, 1],
                                          physicsClientId=cid)
        for j in self._joints:
            p.resetJointState(self._robot, j, self._nominal_q[j], 0.0, physicsClientId=cid)
        self._initial_state = p.saveState(physicsClientId=cid)

    def _leg_ik(self, dx: float, dy: float, height: float) -> np.ndarray:
        """Joint angles (hip roll, hip pitch, knee, ankle pitch, ankle roll) that put one leg's
        ankle ``dx`` ahead of and ``dy`` beside (+y) its hip, ``height`` below it, with the
        torso level and the foot flat. Pitch angles follow the URDF's convention (positive
        swings the part below backwards); the knee bends forward."""
        r = self.config.robot
        roll = math.atan2(dy, height)
        hz = math.hypot(height, dy)  # hip-to-ankle length in the rolled leg plane, vertical part
        d = math.hypot(dx, hz)
        reach = r.thigh_length_m + r.shank_length_m
        if d >= reach:
            raise ValueError(f"the start pose puts the ankle {d:.3f} m from the hip, beyond the "
                             f"leg's {reach:.3f} m: lower init_hip_height_m or the split")
        # Two links: law of cosines for the knee, then the thigh's angle from vertical.
        lt, ls = r.thigh_length_m, r.shank_length_m
        knee = math.pi - math.acos((lt ** 2 + ls ** 2 - d ** 2) / (2 * lt * ls))
        beta = math.atan2(dx, hz)
        alpha = math.asin(ls * math.sin(knee) / d)
        thigh = beta + alpha  # thigh angle forward of vertical
        hip_pitch = -thigh
        ankle_pitch = -(hip_pitch + knee)
        return np.array([roll, hip_pitch, knee, ankle_pitch, -roll])

    def _lowest_sole_z(self) -> float:
        states = p.getLinkStates(self._robot, self._feet, physicsClientId=self._client)
        lowest = np.inf
        for state in states:
            pos, orn = np.array(state[4]), state[5]
            rot = np.array(p.getMatrixFromQuaternion(orn)).reshape(3, 3)
            lowest = min(lowest, float((pos + self._foot_corners @ rot.T)[:, 2].min()))
        return lowest

    # ------------------------------------------------------------------ gymnasium API --
    def set_wind_level(self, level: int) -> None:
        """Blow at Beaufort ``level`` from the next reset on (a wind curriculum; the episode
        under way keeps its wind)."""
        self.config = dataclasses.replace(
            self.config, wind_level=check_wind_level(level, "set_wind_level"))

    def set_wind_settings(self, settings: dict) -> None:
        """From the next reset on, blow with these wind settings (WindConfig fields by name,
        gustwind.config.CURRICULUM_SETTINGS; env.settings_curriculum). The episode under way
        keeps its wind. A bad name or value is a ValueError naming it; nothing changes."""
        unknown = sorted(set(settings) - set(CURRICULUM_SETTINGS))
        if unknown:
            raise ValueError(f"set_wind_settings: {unknown} cannot change during training; it "
                             f"takes the wind's settings, {', '.join(CURRICULUM_SETTINGS)}")
        config = dataclasses.replace(
            self.config, wind=dataclasses.replace(self.config.wind, **settings))
        validate_config(config)
        self.config = config

    def set_episode_wind_levels(self, levels) -> None:
        """From the next reset on, draw each episode's Beaufort level from ``levels`` (as
        ``episode_wind_levels`` does; a curriculum of level sets). The episode under way
        keeps its wind."""
        if isinstance(levels, (str, bytes)) or not hasattr(levels, "__iter__"):
            raise ValueError(f"set_episode_wind_levels takes a list of Beaufort levels, got {levels!r}")
        checked = tuple(check_wind_level(level, "set_episode_wind_levels") for level in levels)
        if not checked:
            raise ValueError("set_episode_wind_levels needs at least one Beaufort level, got []")
        self.config = dataclasses.replace(
            self.config, wind=dataclasses.replace(self.config.wind, episode_wind_levels=checked))

    @property
    def wind_level(self) -> int:
        """The Beaufort level new episodes blow at (``config.wind_level``)."""
        return int(self.config.wind_level)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        cid, cfg, rng = self._client, self.config, self.np_random
        e = cfg.episode
        # Flush the previous episode's contact manifolds first: restoreState keeps them, and
        # with soft contact (mathworks) their warm-started impulses carried into the next
        # episode, so one seed's episode depended on the episode before it.
        p.resetBasePositionAndOrientation(self._robot, [0, 0, 100.0], [0, 0, 0, 1],
                                          physicsClientId=cid)
        p.performCollisionDetection(physicsClientId=cid)
        p.restoreState(self._initial_state, physicsClientId=cid)
        q = self._nominal_q.copy()
        base_velocity = np.zeros(3)
        self.perturbed = bool(rng.random() < e.init_perturb_probability)
        if self.perturbed:  # MathWorks: half the episodes start with small random offsets
            if e.init_reset_mode == "split_stance":
                q = self._split_stance(rng)
            else:
                q += rng.uniform(-e.init_joint_noise_rad, e.init_joint_noise_rad, N_JOINTS)
            if rng.random() < e.init_velocity_probability:
                vy = (e.init_lateral_velocity_noise_mps if e.init_lateral_velocity_noise_mps >= 0
                      else e.init_velocity_noise_mps)
                base_velocity[:2] = rng.uniform(-1.0, 1.0, 2) * (e.init_velocity_noise_mps, vy)
        for j in self._joints:
            p.resetJointState(self._robot, j, q[j], 0.0, physicsClientId=cid)
        p.resetBasePositionAndOrientation(self._robot, [0, 0, self._nominal_z], [0, 0, 0, 1],
                                          physicsClientId=cid)
        # Put the lowest sole corner on the ground (perturbed joints move the feet).
        z = self._nominal_z - self._lowest_sole_z() + 1e-4
        p.resetBasePositionAndOrientation(self._robot, [0, 0, z], [0, 0, 0, 1],
                                          physicsClientId=cid)
        p.resetBaseVelocity(self._robot, base_velocity.tolist(), [0, 0, 0], physicsClientId=cid)
        p.setJointMotorControlArray(self._robot, self._joints, p.VELOCITY_CONTROL,
                                    targetVelocities=[0.0] * N_JOINTS, forces=[0.0] * N_JOINTS,
                                    physicsClientId=cid)
        # Domain randomisation of the wind: this episode's level and direction drawn from the
        # configured choices (the draws come last, so without them the stream is unchanged).
        wind, level = cfg.wind, self.wind_level
        if wind.episode_wind_levels:
            level = int(wind.episode_wind_levels[rng.integers(len(wind.episode_wind_levels))])
        if wind.episode_wind_directions_rad:
            choices = wind.episode_wind_directions_rad
            wind = dataclasses.replace(
                wind, wind_direction_rad=float(choices[rng.integers(len(choices))]))
        if level < len(wind.level_force_scales):  # a level's own force multiplier
            wind = dataclasses.replace(wind, wind_force_scale=wind.wind_force_scale
                                       * float(wind.level_force_scales[level]))
        self._episode_wind_level = level
        self._wind = WindModel(wind, level, rng)
        self._wind.reset()
        self._step = 0
        self._action = np.zeros(N_JOINTS)
        self._reference_z = z
        self._read_state()
        self._qdd = np.zeros(N_JOINTS)
        p.performCollisionDetection(physicsClientId=cid)
        self._contacts = self._foot_contacts()
        self._gait = GaitTracker(*self._contacts)
        self._terminated_reason = K.TERMINATION_NONE
        info = self._info(reward_terms={name: 0.0 for name, _ in self._terms})
        return self._observation(), info

    def _split_stance(self, rng) -> np.ndarray:
        """MathWorks' walkerResetFcn: the left ankle x uniform in +-init_split_x_m from its
        hip, the right at minus that; each foot outwards by uniform 0..init_split_y_m; the hips
        keep their nominal height (the torso drops so that both feet stay on the ground)."""
        e = self.config.episode
        dx = float(rng.uniform(-e.init_split_x_m, e.init_split_x_m))
        out = rng.uniform(0.0, e.init_split_y_m, 2)
        hip_pitch, knee = self._nominal_q[1], self._nominal_q[2]
        r = self.config.robot
        height = r.thigh_length_m * math.cos(hip_pitch) + r.shank_length_m * math.cos(hip_pitch + knee)
        # Both ankles at one height below the hips, as far from them as the longer reach allows.
        reach = r.thigh_length_m + r.shank_length_m
        height = min(height, 0.98 * math.sqrt(reach ** 2 - dx ** 2 - max(out) ** 2))
        return np.concatenate([self._leg_ik(dx, float(out[0]), height),
                               self._leg_ik(-dx, -float(out[1]), height)])

    def step(self, action):
        if self._wind is None:
            raise RuntimeError("call reset() before step()")
        a = np.asarray(action, dtype=np.float64)
        if a.shape != (N_JOINTS,):
            raise ValueError(f"action must have shape ({N_JOINTS},) (one value per joint in "
                             f"[-1, 1]), got shape {a.shape}")
        if not np.all(np.isfinite(a)):
            bad = np.flatnonzero(~np.isfinite(a)).tolist()
            raise ValueError(f"action has NaN or infinite values at indices {bad}; the physics "
                             "was not stepped")
        a = np.clip(a, -1.0, 1.0)
        cid, robot = self._client, self._robot
        force = self._wind.step()
        wind_on = self._wind.force_n > 0.0
        if self._linear_damping > 0.0:
            # World damping on the torso's linear velocity, as one push with the wind's.
            force = force - self._linear_damping * self._vel
            wind_on = True
        if wind_on:
            # The drag acts at the torso's centre of mass (the base origin, so no spurious
            # torque), in the torso frame of the step's start: the torso turns little in 25 ms.
            rot = np.array(p.getMatrixFromQuaternion(self._orn)).reshape(3, 3)
            force_link = (rot.T @ force).tolist()
            origin = (0.0, 0.0, 0.0)
        actuators = self._actuators
        joints, update_every = self._joints, self._update_every
        fast = actuators.friction_nm == 0.0
        free_speeds = actuators.free_speeds(a)
        speeds = self._qd.tolist()
        damping = self._angular_damping
        if fast and update_every == 1 and not damping:
            # The default hot loop: the motor's torque-speed curve at every substep's joint
            # speeds (gustwind.actuator), one wind push, one physics step.
            b = actuators.back_emf_damping_nms_per_rad
            for k in range(self.substeps):
                if k:
                    speeds = [s[1] for s in p.getJointStates(robot, joints, physicsClientId=cid)]
                p.setJointMotorControlArray(
                    robot, joints, p.VELOCITY_CONTROL, targetVelocities=free_speeds,
                    forces=[b * abs(f - v) for f, v in zip(free_speeds, speeds)],
                    physicsClientId=cid)
                if wind_on:
                    # PyBullet clears external forces after every stepSimulation.
                    p.applyExternalForce(robot, -1, force_link, origin, p.LINK_FRAME,
                                         physicsClientId=cid)
                p.stepSimulation(physicsClientId=cid)
        else:
            # The general loop: motor updates every `update_every` substeps, Coulomb friction,
            # and the world's rotational damping on the torso, -c omega as an explicit torque
            # at every substep (stable: c dt / I is ~0.4 on the torso box at 800 Hz).
            omega = self._ang_vel
            for k in range(self.substeps):
                if k % update_every == 0:
                    if k:
                        speeds = [s[1] for s in p.getJointStates(robot, joints,
                                                                 physicsClientId=cid)]
                    if fast:
                        targets, forces = free_speeds, actuators.force_limits(free_speeds, speeds)
                    else:
                        targets, forces = actuators.motor_settings(a, np.array(speeds))
                    p.setJointMotorControlArray(robot, joints, p.VELOCITY_CONTROL,
                                                targetVelocities=targets, forces=forces,
                                                physicsClientId=cid)
                if wind_on:
                    p.applyExternalForce(robot, -1, force_link, origin, p.LINK_FRAME,
                                         physicsClientId=cid)
                if damping:
                    if k:
                        omega = p.getBaseVelocity(robot, physicsClientId=cid)[1]
                    p.applyExternalTorque(robot, -1, [-damping * w for w in omega],
                                          p.WORLD_FRAME, physicsClientId=cid)
                p.stepSimulation(physicsClientId=cid)
        self._step += 1
        self._action = a
        previous_qd = self._qd
        self._read_state()
        self._qdd = (self._qd - previous_qd) / self.control_period_s
        self._contacts = self._foot_contacts()
        self._gait.update(*self._contacts)
        reward_terms = {name: weight * getattr(self, f"_term_{name}")()
                        for name, weight in self._terms}
        reward = float(sum(reward_terms.values()))
        self._terminated_reason = self._termination()
        if not self._state_is_finite(reward):
            # A blown-up state must not flow on into a learner (np.clip keeps NaN): the
            # episode ends here, the reward and the observation are zeroed, and info says
            # why. It is not a fall (HER leaves it alone).
            self._terminated_reason = K.TERMINATION_NON_FINITE
            reward = 0.0
            reward_terms = {name: 0.0 for name in reward_terms}
        terminated = self._terminated_reason != K.TERMINATION_NONE
        truncated = (not terminated) and self._step >= self.max_episode_steps
        if truncated:
            self._terminated_reason = K.TERMINATION_TIME_LIMIT
        info = self._info(reward_terms)
        return self._observation(), reward, terminated, truncated, info

    # ------------------------------------------------------------------ state --
    def _read_state(self) -> None:
        cid, robot = self._client, self._robot
        pos, self._orn = p.getBasePositionAndOrientation(robot, physicsClientId=cid)
        self._pos = np.array(pos)
        self._rpy = np.array(p.getEulerFromQuaternion(self._orn))
        lin, ang = p.getBaseVelocity(robot, physicsClientId=cid)
        self._vel, self._ang_vel = np.array(lin), np.array(ang)
        states = p.getJointStates(robot, self._joints, physicsClientId=cid)
        self._q = np.array([s[0] for s in states])
        self._qd = np.array([s[1] for s in states])

    def _foot_contacts(self) -> tuple[bool, bool]:
        points = p.getContactPoints(self._robot, self._ground, physicsClientId=self._client)
        links = {pt[3] for pt in points}
        return self._feet[0] in links, self._feet[1] in links

    def _state_is_finite(self, reward: float) -> bool:
        return bool(math.isfinite(reward) and np.all(np.isfinite(self._pos))
                    and np.all(np.isfinite(self._vel)) and np.all(np.isfinite(self._ang_vel))
                    and np.all(np.isfinite(self._q)) and np.all(np.isfinite(self._qd))
                    and np.all(np.isfinite(self._wind.force_vec_n)))

    def _termination(self) -> str:
        e = self.config.episode
        if self._pos[2] < e.min_com_height_m:
            return K.TERMINATION_COM_LOW
        q = self._q - self._nominal_q if e.joint_angle_limit_from_start else self._q
        if np.any(np.abs(q) > e.max_joint_angle_rad):
            return K.TERMINATION_JOINT_ANGLE
        if abs(self._pos[1]) > e.max_lateral_deviation_m:
            return K.TERMINATION_OFF_PATH
        return K.TERMINATION_NONE

    def _observation(self) -> np.ndarray:
        wind = self._wind.force_vec_n
        noise = self.config.wind.wind_sensor_noise_n
        if noise > 0:
            wind = wind + noise * self.np_random.standard_normal(3)
        obs = np.concatenate((self._pos[1:3], self._vel, self._rpy, self._ang_vel, self._q,
                               self._qd, self._action, wind)).astype(np.float32)
        if self._terminated_reason == K.TERMINATION_NON_FINITE:
            return np.zeros_like(obs)
        return np.clip(obs, -OBS_BOUND, OBS_BOUND, out=obs)

    def _info(self, reward_terms: dict) -> dict:
        elapsed = self._step * self.control_period_s
        distance = float(self._pos[0])
        info = {
            K.WIND_FORCE_N: float(self._wind.force_n),
            K.WIND_FORCE_VEC_N: self._wind.force_vec_n.copy(),
            K.WIND_SPEED_MPS: float(self._wind.speed_mps),
            K.WIND_DIRECTION_RAD: float(self._wind.direction_rad),
            K.WIND_LEVEL: self._episode_wind_level,
            K.DISTANCE_M: distance,
            K.LATERAL_DEVIATION_M: float(self._pos[1]),
            K.FORWARD_SPEED_MPS: float(self._vel[0]),
            K.EPISODE_MEAN_FORWARD_SPEED_MPS: distance / elapsed if elapsed > 0 else 0.0,
            K.COM_HEIGHT_M: float(self._pos[2]),
            K.FELL: self._terminated_reason not in (K.TERMINATION_NONE,
                                                    K.TERMINATION_TIME_LIMIT,
                                                    K.TERMINATION_NON_FINITE),
            K.NON_FINITE: self._terminated_reason == K.TERMINATION_NON_FINITE,
            K.TERMINATION_REASON: self._terminated_reason,
            K.STEP: self._step,
            K.LEFT_FOOT_CONTACT: bool(self._contacts[0]),
            K.RIGHT_FOOT_CONTACT: bool(self._contacts[1]),
            K.EPISODE_FLIGHT_FRACTION: self._gait.flight_fraction,
            K.EPISODE_ALTERNATING_STEPS: self._gait.alternating_steps,
        }
        for name, value in reward_terms.items():
            info[self._term_keys[name]] = float(value)
        return info

    # ------------------------------------------------------------------ reward terms --
    # Each returns the unweighted quantity; REWARD_TERMS + RewardConfig give the weights.
    def _term_forward_velocity(self) -> float:
        """Torso forward speed vx, m/s (paper 2.5.1; MathWorks)."""
        return float(self._vel[0])

    def _term_lateral_deviation(self) -> float:
        """Squared lateral offset from the path y^2, m^2 (paper 2.5.3; MathWorks)."""
        return float(self._pos[1] ** 2)

    def _term_vertical_offset(self) -> float:
        """(z - h)^2 in m^2, z the torso height, h its height at reset, no dead band: MathWorks'
        z-hat ("normalized vertical translation displacement"; its 0.05 m scale is the
        observation's, not the reward's)."""
        return float((self._pos[2] - self._reference_z) ** 2)

    def _term_vertical_displacement(self) -> float:
        """dz^2 in m^2 when |dz| exceeds the dead band, else 0; dz = torso height minus its
        height at reset (paper 2.5.4)."""
        dz = self._pos[2] - self._reference_z
        return float(dz ** 2) if abs(dz) > self.config.rewards.rs_vertical_deadband_m else 0.0

    def _term_action(self) -> float:
        """Sum of the squared (normalised) actions of the step just taken (paper 2.5.5)."""
        return float(np.dot(self._action, self._action))

    def _term_joint_acceleration(self) -> float:
        """Sum of squared joint accelerations over the control step, in joint_accel_unit
        (paper 2.5.6); acceleration = change of joint speed over the step / Ts."""
        scaled = self._qdd / self.config.rewards.joint_accel_unit_rad_s2
        return float(np.dot(scaled, scaled))

    def _term_alive(self) -> float:
        """Ts / Tf: the per-step share of the survival bonus (paper 2.5.2)."""
        return self.control_period_s / self.config.episode.episode_duration_s

    def _term_feet_air_time(self) -> float:
        """At an alternating touch-down in this step, min(the landing foot's swing,
        feet_air_time_cap_s) - feet_air_time_threshold_s in s; else 0 (beyond the paper)."""
        swing = self._gait.swing_steps
        if not swing:
            return 0.0
        r = self.config.rewards
        return min(swing * self.control_period_s, r.feet_air_time_cap_s) - r.feet_air_time_threshold_s

    # ------------------------------------------------------------------ rendering --
    def render(self):
        if self.render_mode != "rgb_array":
            return None
        e, cid = self.config.episode, self._client
        width, height = e.render_width_px, e.render_height_px
        target = self._pos.tolist() if self._wind is not None else [0, 0, 0.2]
        view = p.computeViewMatrixFromYawPitchRoll(target, 0.7, 50, -20, 0, 2, physicsClientId=cid)
        proj = p.computeProjectionMatrixFOV(60, width / height, 0.01, 10, physicsClientId=cid)
        _, _, rgba, _, _ = p.getCameraImage(width, height, view, proj,
                                            renderer=p.ER_TINY_RENDERER, physicsClientId=cid)
        return np.asarray(rgba, dtype=np.uint8).reshape(height, width, 4)[:, :, :3].copy()

    def close(self):
        if self._client >= 0:
            try:
                p.disconnect(physicsClientId=self._client)
            except p.error:
                pass
            self._client = -1

    def __del__(self):
        try:
            self.close()
        except Exception:
            pass

    # ------------------------------------------------------------------ for tests/tools --
    @property
    def physics_client(self) -> int:
        """The PyBullet client id of this env (for tests that set joint states directly)."""
        return self._client

    @property
    def robot_id(self) -> int:
        """The PyBullet body id of the robot."""
        return self._robot

    @property
    def nominal_joint_angles_rad(self) -> np.ndarray:
        """The unperturbed initial joint angles (a slight crouch), rad, action order."""
        return self._nominal_q.copy()

    @property
    def reference_height_m(self) -> float:
        """Torso height at reset, m: the zero of the reshaped reward's vertical displacement."""
        return float(self._reference_z)

