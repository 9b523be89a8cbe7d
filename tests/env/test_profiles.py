"""Dynamics profiles: "mathworks" (the paper's robot) and "geared"; each profile field acts as
its physics says (real PyBullet)."""
import math
import warnings

import gymnasium as gym
import numpy as np
import pybullet as p
import pytest
from gymnasium.utils.env_checker import check_env

from gustwind import info_keys as K
from gustwind.config import FIELD_GROUP, GRAVITY_MPS2, PROFILES, WindConfig, make_config
from gustwind.env import OBS_FIELDS, GustyBipedEnv
from gustwind.wind import TABLE2, WindModel


@pytest.fixture
def mathworks():
    e = GustyBipedEnv(profile="mathworks", wind_level=0)
    yield e
    e.close()


def test_profile_sets_its_fields_and_named_fields_override_it():
    c = make_config(profile="mathworks")
    assert c.profile == "mathworks"
    assert (c.actuator.max_torque_nm, c.actuator.no_load_speed_rad_s) == (3.0, 3.0)
    assert c.robot.contact_stiffness_npm == 500.0 and c.robot.contact_damping_nspm == 50.0
    assert c.robot.torso_angular_damping_nmspr == 5e-2
    assert c.episode.init_reset_mode == "split_stance"
    c = make_config(profile="mathworks", max_torque_nm=2.0, contact_stiffness_npm=0.0)
    assert c.actuator.max_torque_nm == 2.0 and c.robot.contact_stiffness_npm == 0.0
    assert c.robot.torso_angular_damping_nmspr == 5e-2
    assert make_config(profile="mathworks") == make_config()  # the default
    assert make_config(profile="geared").actuator.max_torque_nm == 0.45
    for name, values in PROFILES.items():
        assert make_config(profile=name).profile == name
        assert set(values) <= set(FIELD_GROUP)  # every profile field is a real setting


def test_unknown_profile_is_a_one_line_error_naming_the_choices():
    with pytest.raises(ValueError, match=r"profile must be one of \['geared', 'mathworks'\]"):
        make_config(profile="simscape")


@pytest.mark.parametrize("profile", sorted(PROFILES))
def test_check_env_passes_on_every_profile(profile):
    e = gym.make("gustwind/GustyBiped-v0", profile=profile)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            check_env(e.unwrapped, skip_render_check=True)
    finally:
        e.close()


@pytest.mark.parametrize("profile", sorted(PROFILES))
def test_table2_wind_holds_on_every_profile(profile):
    # The wind acts on the torso's 8 x 8 cm face on both robots: the same calibrated forces.
    c = make_config(profile=profile)
    assert c.wind == WindConfig() and (c.robot.torso_width_m, c.robot.torso_height_m) == (0.08, 0.08)
    for level, (_, force) in TABLE2.items():
        assert WindModel(c.wind, level, np.random.default_rng(0)).expected_force_n() == pytest.approx(force)


def _lift(env):
    """Hang the torso from the world (fixed constraint) so the legs swing freely."""
    cid, robot = env.physics_client, env.robot_id
    pos, orn = p.getBasePositionAndOrientation(robot, physicsClientId=cid)
    p.resetBasePositionAndOrientation(robot, [pos[0], pos[1], 0.5], orn, physicsClientId=cid)
    p.createConstraint(robot, -1, -1, -1, p.JOINT_FIXED, [0, 0, 0], [0, 0, 0], [0, 0, 0.5],
                       physicsClientId=cid)
    env._read_state()  # state set directly: read it again


def _settled_knee_speed(action_value):
    e = GustyBipedEnv(profile="mathworks", wind_level=0)
    try:
        e.reset(seed=0)
        _lift(e)
        action = np.zeros(10, np.float32)
        action[2] = action_value  # left knee, flexing
        for _ in range(3):
            obs, *_ = e.step(action)
        return float(obs[OBS_FIELDS["joint_velocities_rad_s"]][2])
    finally:
        e.close()


def test_constant_action_drives_a_joint_at_the_speed_the_damping_predicts():
    # torque = 3 a - 1 omega: a free joint's settled speed rises 3 rad/s per unit of action
    # (max torque / damping). It settles about 0.2 rad/s below 3 a: the velocity motor stops
    # pushing when the curve's force limit b (3 a - omega) gets that small (docs/env.md).
    speeds = [_settled_knee_speed(a) for a in (0.25, 0.5)]
    assert (speeds[1] - speeds[0]) / 0.25 == pytest.approx(3.0, rel=0.05)
    assert 0.0 < 0.75 - speeds[0] < 0.3


def _sink_when_held(env) -> tuple[int, float]:
    """(contact points, mean penetration m) of the robot held in its start crouch by stiff
    position motors for 2 s of physics."""
    env.reset(seed=0)
    cid, robot = env.physics_client, env.robot_id
    p.setJointMotorControlArray(robot, list(range(10)), p.POSITION_CONTROL,
                                targetPositions=env.nominal_joint_angles_rad.tolist(),
                                forces=[5.0] * 10, physicsClientId=cid)
    for _ in range(1600):
        p.stepSimulation(physicsClientId=cid)
    points = p.getContactPoints(robot, env._ground, physicsClientId=cid)
    return len(points), -float(np.mean([pt[8] for pt in points]))


def test_standing_robot_sinks_m_g_over_k_into_the_soft_ground(mathworks):
    # 8 contact spheres share the weight: each sinks m g / (8 k) = 2.37 N / 4000 N/m = 0.6 mm.
    n_points, sink = _sink_when_held(mathworks)
    assert n_points == 8
    robot, cid = mathworks.robot_id, mathworks.physics_client
    mass_kg = sum(p.getDynamicsInfo(robot, link, physicsClientId=cid)[0]
                  for link in range(-1, p.getNumJoints(robot, physicsClientId=cid)))
    weight = mass_kg * GRAVITY_MPS2
    assert sink == pytest.approx(weight / (8 * 500.0), rel=0.25)
    rigid = GustyBipedEnv(profile="mathworks", wind_level=0, contact_stiffness_npm=0.0)
    try:
        _, rigid_sink = _sink_when_held(rigid)
    finally:
        rigid.close()
    assert rigid_sink < 0.1 * sink


def test_rotational_world_damping_slows_a_spinning_torso_at_the_predicted_rate():
    # Zero gravity, the robot spinning about z: d(I w)/dt = -c w, so w decays as exp(-c t / I)
    # with I the whole robot's yaw inertia (the legs turn with the torso).
    rates = {}
    for c in (0.0, 5e-2):
        e = GustyBipedEnv(profile="mathworks", wind_level=0, torso_angular_damping_nmspr=c)
        try:
            e.reset(seed=0)
            cid, robot = e.physics_client, e.robot_id
            p.setGravity(0, 0, 0, physicsClientId=cid)
            pos, orn = p.getBasePositionAndOrientation(robot, physicsClientId=cid)
            p.resetBasePositionAndOrientation(robot, [pos[0], pos[1], 0.5], orn, physicsClientId=cid)
            p.resetBaseVelocity(robot, [0, 0, 0], [0, 0, 2.0], physicsClientId=cid)
            for j in range(10):
                p.resetJointState(robot, j, 0.0, 0.0, physicsClientId=cid)
            e._read_state()  # state set directly: read it again
            inertia = _yaw_inertia(cid, robot)
            w0 = 2.0
            for _ in range(4):
                obs, *_ = e.step(np.zeros(10, np.float32))
            w = obs[OBS_FIELDS["torso_angular_velocity_rad_s"]][2]
            rates[c] = -math.log(w / w0) / (4 * 0.025)
        finally:
            e.close()
    assert abs(rates[0.0]) < 0.05
    assert rates[5e-2] == pytest.approx(5e-2 / inertia, rel=0.2)


def _yaw_inertia(cid, robot):
    """The robot's moment of inertia about the vertical axis through its base, kg m^2."""
    base_pos = np.array(p.getBasePositionAndOrientation(robot, physicsClientId=cid)[0])
    total = 0.0
    for link in range(-1, p.getNumJoints(robot, physicsClientId=cid)):
        info = p.getDynamicsInfo(robot, link, physicsClientId=cid)
        mass, local = info[0], info[2]
        if link == -1:
            com = base_pos
        else:
            com = np.array(p.getLinkState(robot, link, physicsClientId=cid)[0])
        r2 = float(np.sum((com - base_pos)[:2] ** 2))
        total += local[2] + mass * r2  # legs hang straight: their local z is vertical
    return total


def test_split_stance_puts_both_feet_on_the_ground_apart_along_x(mathworks):
    seen = 0
    for seed in range(12):
        obs, info = mathworks.reset(seed=seed)
        if not mathworks.perturbed:
            continue
        cid, robot = mathworks.physics_client, mathworks.robot_id
        feet = [np.array(s[0]) for s in p.getLinkStates(robot, [4, 9], physicsClientId=cid)]
        q = obs[OBS_FIELDS["joint_angles_rad"]]
        assert np.all(np.abs(q) < mathworks.config.episode.max_joint_angle_rad)
        assert feet[0][2] == pytest.approx(feet[1][2], abs=2e-3)  # both soles down
        assert feet[0][0] == pytest.approx(-feet[1][0], abs=0.01)  # mirrored along x
        assert abs(feet[0][0]) <= 0.05 + 0.01
        seen += 1
    assert seen >= 3


def test_nominal_start_has_the_hips_18_cm_above_the_ankles(mathworks):
    q = mathworks.nominal_joint_angles_rad
    r = mathworks.config.robot
    height = r.thigh_length_m * math.cos(q[1]) + r.shank_length_m * math.cos(q[1] + q[2])
    assert height == pytest.approx(0.18, abs=1e-6)
    assert q[1] + q[2] + q[3] == pytest.approx(0.0, abs=1e-9)  # foot flat


def test_mathworks_zero_action_episode_runs_and_reports_a_fall():
    e = GustyBipedEnv(profile="mathworks", wind_level=3)
    try:
        e.reset(seed=0)
        for _ in range(400):
            obs, reward, terminated, truncated, info = e.step(np.zeros(10, np.float32))
            assert np.all(np.isfinite(obs)) and math.isfinite(reward)
            if terminated or truncated:
                break
        assert terminated and info[K.FELL]
    finally:
        e.close()


def test_the_joint_angle_limit_can_be_measured_from_the_start_pose():
    # The mathworks knee starts at 51.7 deg: a 20 deg bend more is 71.7 deg absolute (ends
    # the episode) but 20 deg from the start (goes on) with joint_angle_limit_from_start.
    for relative, ends in ((False, True), (True, False)):
        e = GustyBipedEnv(profile="mathworks", wind_level=0, joint_angle_limit_from_start=relative)
        try:
            e.reset(seed=1)
            cid, robot = e.physics_client, e.robot_id
            knee = e.nominal_joint_angles_rad[2] + math.radians(20)
            p.resetJointState(robot, 2, knee, 0.0, physicsClientId=cid)
            e._read_state()  # state set directly: read it again
            *_, terminated, _, info = e.step(np.zeros(10, np.float32))
            assert (info[K.TERMINATION_REASON] == K.TERMINATION_JOINT_ANGLE) == ends, relative
        finally:
            e.close()


def test_command_line_settings_are_read_as_json_where_they_parse():
    from gustwind.config import parse_settings

    assert parse_settings(["joint_accel_unit_rad_s2=300", "profile=mathworks",
                           "calibrate_to_table2=false"]) == {
        "joint_accel_unit_rad_s2": 300, "profile": "mathworks", "calibrate_to_table2": False}
    with pytest.raises(ValueError, match="expected NAME=VALUE"):
        parse_settings(["joint_accel_unit_rad_s2"])



@pytest.mark.parametrize("profile", sorted(PROFILES))
def test_a_seeded_episode_does_not_depend_on_the_episode_before_it(profile):
    # On soft ground restoreState kept the last episode's contact manifolds, and their
    # warm-started impulses changed the next episode (found as a CMA-ES objective that a
    # fresh env could not replay; these are two of that run's candidates); reset now
    # flushes them.
    from gustwind import gaits

    first, second = (gaits.to_config(np.array(x), 0.025) for x in (
        [0.945, 0.247, 0.535, 0.068, 0.716, 0.003, 0.736, 0.343, 0.33, 0.193],
        [0.904, 0.021, 0.586, 0.015, 0.783, 0.225, 0.257, 0.314, 0.261, 0.401]))
    fresh = GustyBipedEnv(profile=profile, wind_level=3)
    used = GustyBipedEnv(profile=profile, wind_level=3)
    try:
        expected = gaits.episode_returns(second, fresh, [0])
        gaits.episode_returns(first, used, [0])
        assert gaits.episode_returns(second, used, [0]) == expected
    finally:
        fresh.close()
        used.close()
