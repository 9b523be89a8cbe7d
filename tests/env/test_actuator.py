"""The DC-motor actuator model: torque-speed curve, speed cap, and its PyBullet realisation."""
import numpy as np
import pybullet as p
import pytest

from gustwind.actuator import Actuators
from gustwind.config import ActuatorConfig
from gustwind.env import GustyBipedEnv


def test_curve_gives_stall_torque_at_rest_and_zero_at_no_load_speed():
    act = Actuators(ActuatorConfig(max_torque_nm=0.45, no_load_speed_rad_s=10.0))
    _, forces = act.motor_settings(np.ones(3), np.array([0.0, 5.0, 10.0]))
    np.testing.assert_allclose(forces, [0.45, 0.225, 0.0], atol=1e-12)
    # braking: against the motion the motor gives more than stall (back-EMF adds)
    assert act.motor_settings(np.array([1.0]), np.array([-5.0]))[1][0] == pytest.approx(0.675)
    # the linear curve's peak power, stall torque x no-load speed / 4, at half that speed
    speeds = np.linspace(0.0, 10.0, 101)
    power = act.motor_settings(np.ones(101), speeds)[1] * speeds
    assert power.max() == pytest.approx(0.45 * 10 / 4) and speeds[power.argmax()] == 5.0


def test_motor_settings_target_the_free_speed_with_the_curve_torque():
    act = Actuators(ActuatorConfig(max_torque_nm=0.45, no_load_speed_rad_s=10.0))
    action = np.array([1.0, -0.5, 0.0, 0.2])
    speed = np.array([2.0, 1.0, 3.0, 2.0])
    targets, forces = act.motor_settings(action, speed)
    np.testing.assert_allclose(targets, [10.0, -5.0, 0.0, 2.0])
    np.testing.assert_allclose(forces, np.abs(0.45 * action - 0.045 * speed), atol=1e-12)
    assert act.force_limits(act.free_speeds(action), speed.tolist()) == pytest.approx(forces)


def test_friction_holds_weak_commands_and_weakens_strong_ones():
    act = Actuators(ActuatorConfig(max_torque_nm=0.45, no_load_speed_rad_s=10.0),
                    friction_nm=0.05)
    targets, forces = act.motor_settings(np.array([0.05, 1.0]), np.zeros(2))
    np.testing.assert_allclose(targets, [0.0, 10.0])
    np.testing.assert_allclose(forces, [0.05, 0.40], atol=1e-12)


def _free_joint_env(**overrides):
    """Robot in the air without gravity: joints move against nothing but their motors."""
    env = GustyBipedEnv(wind_level=0, gravity_mps2=0.0, init_perturb_probability=0.0,
                        **overrides)
    env.reset(seed=0)
    p.resetBasePositionAndOrientation(env.robot_id, [0, 0, 1.0], [0, 0, 0, 1],
                                      physicsClientId=env.physics_client)
    env._read_state()  # state set directly: read it again
    return env


@pytest.mark.parametrize("max_torque_nm", [0.45, 3.0])
def test_a_free_joint_runs_fast_but_never_past_its_free_speed(max_torque_nm):
    speeds = {}
    for action_value in (1.0, 0.5):
        env = _free_joint_env(max_torque_nm=max_torque_nm, no_load_speed_rad_s=8.0)
        try:
            action = np.zeros(10, np.float32)
            action[2] = action_value  # left knee, flexing from 0.5 rad
            for _ in range(2):
                obs, *_ = env.step(action)
                speed = float(obs[21 + 2])
                # never beyond the free-running speed action x no-load speed
                assert speed <= action_value * 8.0 * 1.001
            speeds[action_value] = speed
        finally:
            env.close()
    # The other joints' motors brake the reaction of the floating chain, so the knee settles
    # below its free speed, but it is fast, and half the voltage gives about half the speed.
    assert speeds[1.0] > 0.5 * 8.0
    assert 0.35 < speeds[0.5] / speeds[1.0] < 0.65


def test_a_free_joint_is_braked_when_the_command_is_zero():
    env = _free_joint_env()
    try:
        cid = env.physics_client
        p.resetJointState(env.robot_id, 2, 0.5, 6.0, physicsClientId=cid)
        env._read_state()  # state set directly: read it again
        obs, *_ = env.step(np.zeros(10, np.float32))
        assert abs(obs[21 + 2]) < 3.0  # back-EMF braking slowed it ...
        obs, *_ = env.step(np.zeros(10, np.float32))
        assert abs(obs[21 + 2]) < 1.0  # ... without chatter
    finally:
        env.close()


def test_stale_updates_are_available_as_a_setting():
    env = _free_joint_env(actuator_update_substeps=5)
    try:
        action = np.zeros(10, np.float32)
        action[2] = 1.0
        obs, *_ = env.step(action)
        assert 0.0 < obs[21 + 2] <= 10.0 * 1.001
    finally:
        env.close()
