"""The biped env: API, check_env, terminations, reward terms, determinism, bad input."""
import math
import warnings

import gymnasium as gym
import numpy as np
import pybullet as p
import pytest
from gymnasium.utils.env_checker import check_env

import gustwind
from gustwind import info_keys as K
from gustwind.env import OBS_FIELDS, OPTIONAL_TERMS, REWARD_TERMS, GustyBipedEnv

TS = 0.025


@pytest.fixture
def env():
    e = GustyBipedEnv(wind_level=3)
    yield e
    e.close()


def standing_action(env, obs, kp=1.0):
    """Joint PD towards the initial crouch (a sanity policy, not learning)."""
    q = obs[OBS_FIELDS["joint_angles_rad"]]
    return np.clip(kp * (env.nominal_joint_angles_rad - q) / env.config.actuator.max_torque_nm,
                   -1, 1).astype(np.float32)


# ---------------------------------------------------------------- API and registration --
def test_gym_make_registers_the_env_and_spaces_are_as_documented():
    e = gym.make("gustwind/GustyBiped-v0", wind_level=4, reward="standard")
    try:
        assert e.observation_space.shape == (44,) and e.observation_space.dtype == np.float32
        assert e.action_space.shape == (10,) and e.action_space.dtype == np.float32
        assert np.all(e.action_space.low == -1) and np.all(e.action_space.high == 1)
        obs, info = e.reset(seed=0)
        assert obs.shape == (44,) and obs.dtype == np.float32
        obs, reward, terminated, truncated, info = e.step(e.action_space.sample())
        assert obs.shape == (44,) and isinstance(reward, float)
        assert e.unwrapped.wind_level == 4 and e.unwrapped.reward_name == "standard"
    finally:
        e.close()


def test_observation_fields_cover_44_dims_without_overlap():
    covered = np.zeros(44, int)
    for field in OBS_FIELDS.values():
        covered[field] += 1
    assert np.all(covered == 1)


@pytest.mark.parametrize("render_mode", [None, "rgb_array"])
def test_check_env_passes_without_warnings(render_mode):
    e = gym.make("gustwind/GustyBiped-v0", wind_level=5, render_mode=render_mode)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            check_env(e.unwrapped, skip_render_check=False)
    finally:
        e.close()


def test_direct_construction_passes_check_env_too():
    e = GustyBipedEnv(wind_level=0, reward="standard", max_torque_nm=3.0)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            check_env(e)
        assert e.config.actuator.max_torque_nm == 3.0
    finally:
        e.close()


def test_rgb_array_render_draws_the_robot():
    e = GustyBipedEnv(wind_level=0, render_mode="rgb_array")
    try:
        e.reset(seed=0)
        frame = e.render()
        assert frame.shape == (240, 320, 3) and frame.dtype == np.uint8
        assert frame.std() > 10  # not a blank image
    finally:
        e.close()


def test_info_has_every_documented_key_at_reset_and_step(env):
    obs, info = env.reset(seed=0)
    assert set(K.ALL_STEP_KEYS) <= set(info)
    obs, reward, terminated, truncated, info = env.step(standing_action(env, obs))
    assert set(K.ALL_STEP_KEYS) <= set(info)
    terms = {k: v for k, v in info.items() if k.startswith(K.REWARD_TERM_PREFIX)}
    # the optional terms beyond the paper (weight 0 by default) are left out
    assert set(terms) == {K.REWARD_TERM_PREFIX + name for name, _ in REWARD_TERMS["reshaped"]
                          if name not in OPTIONAL_TERMS}
    assert sum(terms.values()) == pytest.approx(reward)
    assert info[K.WIND_FORCE_VEC_N].shape == (3,)
    assert info[K.WIND_FORCE_N] == pytest.approx(np.linalg.norm(info[K.WIND_FORCE_VEC_N]))
    assert info[K.WIND_FORCE_N] > 0  # level 3
    np.testing.assert_allclose(obs[OBS_FIELDS["wind_force_n"]], info[K.WIND_FORCE_VEC_N],
                               rtol=1e-6)
    assert info[K.STEP] == 1 and info[K.FELL] is False
    assert info[K.TERMINATION_REASON] == K.TERMINATION_NONE
    assert info[K.LEFT_FOOT_CONTACT] and info[K.RIGHT_FOOT_CONTACT]


def test_level_zero_env_has_no_wind():
    e = GustyBipedEnv(wind_level=0)
    try:
        obs, info = e.reset(seed=0)
        for _ in range(5):
            obs, *_, info = e.step(standing_action(e, obs))
            assert info[K.WIND_FORCE_N] == 0.0
            assert np.all(obs[OBS_FIELDS["wind_force_n"]] == 0.0)
    finally:
        e.close()


def test_wind_pushes_the_robot_across_the_path():
    # A strong (level 10) wind along +y moves a passive robot towards +y.
    e = GustyBipedEnv(wind_level=10)
    try:
        obs, _ = e.reset(seed=1)
        for _ in range(20):
            obs, *_, info = e.step(standing_action(e, obs))
        assert info[K.LATERAL_DEVIATION_M] > 0.005
    finally:
        e.close()


# ---------------------------------------------------------------- terminations --
def _step_after(env, set_state):
    obs, _ = env.reset(seed=0)
    set_state(env.physics_client, env.robot_id)
    env._read_state()  # state set directly: read it again
    return env.step(np.zeros(10, np.float32))


def test_joint_angle_beyond_60_degrees_terminates(env):
    def bend(cid, robot):
        p.resetJointState(robot, 0, math.radians(75), 0.0, physicsClientId=cid)  # left hip roll

    _, _, terminated, truncated, info = _step_after(env, bend)
    assert terminated and not truncated
    assert info[K.TERMINATION_REASON] == K.TERMINATION_JOINT_ANGLE and info[K.FELL]


def test_centre_of_mass_below_10_cm_terminates(env):
    def lie_down(cid, robot):  # torso on its side on the ground, joints as they were
        orn = p.getQuaternionFromEuler([math.pi / 2, 0, 0])
        p.resetBasePositionAndOrientation(robot, [0, 0, 0.041], orn, physicsClientId=cid)

    _, _, terminated, _, info = _step_after(env, lie_down)
    assert terminated and info[K.TERMINATION_REASON] == K.TERMINATION_COM_LOW
    assert info[K.COM_HEIGHT_M] < 0.1 and info[K.FELL]


def test_more_than_half_a_metre_off_the_path_terminates(env):
    def shift(cid, robot):
        pos, orn = p.getBasePositionAndOrientation(robot, physicsClientId=cid)
        p.resetBasePositionAndOrientation(robot, [pos[0], 0.55, pos[2]], orn,
                                          physicsClientId=cid)

    _, _, terminated, _, info = _step_after(env, shift)
    assert terminated and info[K.TERMINATION_REASON] == K.TERMINATION_OFF_PATH
    assert info[K.LATERAL_DEVIATION_M] > 0.5 and info[K.FELL]


def test_standing_policy_survives_to_the_400_step_time_limit():
    e = GustyBipedEnv(wind_level=0)
    try:
        obs, _ = e.reset(seed=0)
        for step in range(1, 401):
            obs, reward, terminated, truncated, info = e.step(standing_action(e, obs))
            assert not terminated, info[K.TERMINATION_REASON]
            if truncated:
                break
        assert step == 400 and truncated
        assert info[K.TERMINATION_REASON] == K.TERMINATION_TIME_LIMIT and not info[K.FELL]
        assert info[K.EPISODE_FLIGHT_FRACTION] == 0.0
    finally:
        e.close()


def test_zero_torque_collapses_the_crouch(env):
    obs, _ = env.reset(seed=0)
    for _ in range(150):  # geared within 40 steps; mathworks (1 N m s/rad) within 100
        obs, _, terminated, _, info = env.step(np.zeros(10, np.float32))
        if terminated:
            break
    assert terminated and info[K.FELL]


# ---------------------------------------------------------------- reward terms --
def _ballistic_env(reward):
    """No gravity, no wind, robot in the air: the torso coasts at a set velocity."""
    e = GustyBipedEnv(wind_level=0, reward=reward, gravity_mps2=0.0,
                      init_perturb_probability=0.0, profile="geared")  # no world damping
    e.reset(seed=0)
    cid, robot = e.physics_client, e.robot_id
    p.resetBasePositionAndOrientation(robot, [0.0, 0.1, 0.5], [0, 0, 0, 1], physicsClientId=cid)
    p.resetBaseVelocity(robot, [0.5, 0.2, -0.4], [0, 0, 0], physicsClientId=cid)
    e._read_state()  # state set directly: read it again
    return e


#: MathWorks' weights (vx, y^2, (z - h)^2, Ts/Tf, sum u^2), read from the "Calculate Reward"
#: subsystems of rlWalkingBipedRobot.slx (standard) and walkingRobotRL3D.slx (standard_10joint).
MATHWORKS_WEIGHTS = {"standard": (1.0, -3.0, -50.0, 25.0, -0.02),
                     "standard_10joint": (1.0, -1.5, -25.0, 25.0, -0.03)}


@pytest.mark.parametrize("reward", sorted(MATHWORKS_WEIGHTS))
def test_mathworks_reward_terms_match_hand_computed_values(reward):
    w_vx, w_y, w_z, w_alive, w_u = MATHWORKS_WEIGHTS[reward]
    e = _ballistic_env(reward)
    try:
        h = e.reference_height_m
        _, r, _, _, info = e.step(np.zeros(10, np.float32))  # zero torques: the torso coasts
        y, z = 0.1 + 0.2 * TS, 0.5 - 0.4 * TS  # coasting at (0.5, 0.2, -0.4) m/s from y 0.1, z 0.5
        expected = {
            "forward_velocity": w_vx * 0.5,
            "lateral_deviation": w_y * y ** 2,
            "vertical_offset": w_z * (z - h) ** 2,   # a displacement from the start height
            "alive": w_alive * TS / 10.0,
            "action": 0.0,
        }
        assert set(info) >= {"reward/" + name for name in expected}
        assert "reward/vertical_velocity" not in info  # the zdot^2 misreading is gone
        for name, value in expected.items():
            assert info["reward/" + name] == pytest.approx(value, rel=1e-4, abs=1e-7), name
        assert expected["vertical_offset"] < 0 and expected["lateral_deviation"] < 0
        assert expected["forward_velocity"] > 0
        assert r == pytest.approx(sum(expected.values()), rel=1e-4)
        action = np.linspace(-0.6, 0.3, 10).astype(np.float32)
        _, _, _, _, info = e.step(action)
        assert info["reward/action"] == pytest.approx(
            w_u * float(np.sum(action.astype(float) ** 2)), rel=1e-6)
    finally:
        e.close()


@pytest.mark.parametrize("reward", sorted(MATHWORKS_WEIGHTS))
def test_mathworks_reward_weights_are_the_model_files(reward):
    e = GustyBipedEnv(wind_level=0, reward=reward)
    try:
        weights = dict(e._terms)
        assert tuple(weights[name] for name in ("forward_velocity", "lateral_deviation",
                                                "vertical_offset", "alive", "action")) \
            == MATHWORKS_WEIGHTS[reward]
        assert set(weights) == {"forward_velocity", "lateral_deviation", "vertical_offset",
                                "alive", "action"}
    finally:
        e.close()


def test_vertical_offset_is_zero_at_the_start_pose_and_has_no_dead_band():
    e = GustyBipedEnv(wind_level=0, reward="standard")
    try:
        for seed in range(3):
            e.reset(seed=seed)
            assert e._term_vertical_offset() == 0.0  # z-hat at the start pose
        # 1 cm lower: inside the reshaped reward's 2 cm dead band, still penalised here.
        cid, robot = e.physics_client, e.robot_id
        pos, orn = p.getBasePositionAndOrientation(robot, physicsClientId=cid)
        p.resetBasePositionAndOrientation(robot, [pos[0], pos[1], pos[2] - 0.01], orn,
                                          physicsClientId=cid)
        e._read_state()  # state set directly: read it again
        assert e._term_vertical_offset() == pytest.approx(0.01 ** 2, rel=1e-6)
    finally:
        e.close()


def test_reshaped_reward_terms_match_hand_computed_values():
    e = _ballistic_env("reshaped")
    try:
        z_ref = e.reference_height_m
        _, reward, _, _, info = e.step(np.zeros(10, np.float32))
        y, z = 0.1 + 0.2 * TS, 0.5 - 0.4 * TS
        dz = z - z_ref
        assert abs(dz) > 0.02
        expected = {
            "forward_velocity": 0.8 * 0.5,
            "vertical_displacement": -30.0 * dz ** 2,
            "action": 0.0,
            "lateral_deviation": -2.0 * y ** 2,
            "joint_acceleration": 0.0,
            "alive": 40.0 * TS / 10.0,
        }
        for name, value in expected.items():
            assert info["reward/" + name] == pytest.approx(value, rel=1e-4, abs=1e-7), name
        assert reward == pytest.approx(sum(expected.values()), rel=1e-4)
    finally:
        e.close()


def test_action_and_joint_acceleration_terms_use_the_step_just_taken():
    e = _ballistic_env("reshaped")
    try:
        cid, robot = e.physics_client, e.robot_id
        qd0 = np.array([s[1] for s in p.getJointStates(robot, range(10), physicsClientId=cid)])
        action = np.linspace(-0.5, 0.5, 10).astype(np.float32)
        _, _, _, _, info = e.step(action)
        assert info["reward/action"] == pytest.approx(-0.02 * float(np.sum(action.astype(float) ** 2)))
        qd1 = np.array([s[1] for s in p.getJointStates(robot, range(10), physicsClientId=cid)])
        qdd = (qd1 - qd0) / TS
        assert np.abs(qdd).max() > 10  # the torques did accelerate the joints
        assert e.config.rewards.joint_accel_unit_rad_s2 == 300.0  # the default (issue 11)
        expected = -0.03 * float(np.sum((qdd / e.config.rewards.joint_accel_unit_rad_s2) ** 2))
        assert info["reward/joint_acceleration"] == pytest.approx(expected, rel=1e-6)
    finally:
        e.close()


def test_vertical_displacement_inside_the_2cm_dead_band_is_free():
    e = GustyBipedEnv(wind_level=0, reward="reshaped")
    try:
        obs, _ = e.reset(seed=0)
        _, _, _, _, info = e.step(standing_action(e, obs))
        assert info["reward/vertical_displacement"] == 0.0
    finally:
        e.close()


def test_reward_weights_are_settings_and_zero_removes_a_term():
    e = GustyBipedEnv(wind_level=0, reward="reshaped", rs_alive=0.0)
    try:
        obs, _ = e.reset(seed=0)
        _, _, _, _, info = e.step(standing_action(e, obs))
        assert info["reward/alive"] == 0.0
    finally:
        e.close()


def test_feet_air_time_pays_each_alternating_swing_from_the_contacts():
    """The optional swing term (rs_feet_air_time, beyond the paper): recomputed here from the
    info's foot contacts, an alternating touch-down (the other foot than the last lone one)
    pays min(air, cap) - threshold, every other step 0; and it enters the reward."""
    w, threshold, cap = 10.0, 0.05, 0.2
    e = GustyBipedEnv(wind_level=0, reward="reshaped", rs_feet_air_time=w,
                      feet_air_time_threshold_s=threshold, feet_air_time_cap_s=cap)
    rng = np.random.default_rng(5)
    paid = 0
    try:
        for seed in range(6):
            obs, info = e.reset(seed=seed)
            before = (info[K.LEFT_FOOT_CONTACT], info[K.RIGHT_FOOT_CONTACT])
            air, last = [0, 0], None
            for _ in range(120):
                action = np.clip(standing_action(e, obs) + rng.normal(0, 0.8, 10), -1, 1)
                obs, reward, terminated, truncated, info = e.step(action.astype(np.float32))
                now = (info[K.LEFT_FOOT_CONTACT], info[K.RIGHT_FOOT_CONTACT])
                down = [now[f] and not before[f] for f in (0, 1)]
                expected = 0.0
                if down[0] != down[1]:
                    foot = 0 if down[0] else 1
                    if last is not None and foot != last:
                        expected = w * (min(air[foot] * TS, cap) - threshold)
                    last = foot
                elif down[0] and down[1]:
                    last = None
                air = [0 if now[f] else air[f] + 1 for f in (0, 1)]
                before = now
                assert info["reward/feet_air_time"] == pytest.approx(expected, abs=1e-12)
                paid += expected != 0.0
                terms = [v for k, v in info.items() if k.startswith(K.REWARD_TERM_PREFIX)]
                assert sum(terms) == pytest.approx(reward)
                if terminated or truncated:
                    break
    finally:
        e.close()
    assert paid >= 3  # the random kicks did make alternating steps


@pytest.mark.parametrize("bad, match", [
    (dict(rs_feet_air_time=float("nan")), "rs_feet_air_time must be finite"),
    (dict(feet_air_time_threshold_s=0.3), "threshold <= cap"),
    (dict(feet_air_time_threshold_s=-0.1), "threshold <= cap"),
])
def test_feet_air_time_settings_are_checked(bad, match):
    with pytest.raises(ValueError, match=match):
        GustyBipedEnv(wind_level=0, **bad)


# ---------------------------------------------------------------- determinism, seeding --
def _rollout(env, seed, n_steps=60):
    obs, info = env.reset(seed=seed)
    rng = np.random.default_rng(123)
    observations, rewards = [obs], []
    for _ in range(n_steps):
        action = np.clip(standing_action(env, obs) + rng.normal(0, 0.2, 10), -1, 1)
        obs, reward, terminated, truncated, info = env.step(action.astype(np.float32))
        observations.append(obs)
        rewards.append(reward)
        if terminated or truncated:
            break
    return np.array(observations), np.array(rewards)


def test_same_seed_and_actions_give_identical_trajectories_across_instances():
    a, b = GustyBipedEnv(wind_level=5), GustyBipedEnv(wind_level=5)
    try:
        obs_a, rew_a = _rollout(a, seed=11)
        obs_b, rew_b = _rollout(b, seed=11)
        assert np.array_equal(obs_a, obs_b) and np.array_equal(rew_a, rew_b)
    finally:
        a.close()
        b.close()


def test_reset_with_the_same_seed_replays_after_another_episode(env):
    first = _rollout(env, seed=5)
    _rollout(env, seed=6)
    again = _rollout(env, seed=5)
    assert np.array_equal(first[0], again[0]) and np.array_equal(first[1], again[1])


def test_seeds_draw_different_wind_and_initial_perturbations():
    e = GustyBipedEnv(wind_level=3)
    try:
        starts = [e.reset(seed=s)[0] for s in range(20)]
        perturbed = []
        for s in range(20):
            e.reset(seed=s)
            perturbed.append(e.perturbed)
        assert 3 <= sum(perturbed) <= 17  # about half (MathWorks)
        joints = OBS_FIELDS["joint_angles_rad"]
        nominal = e.nominal_joint_angles_rad
        for obs, was_perturbed in zip(starts, perturbed):
            moved = not np.allclose(obs[joints], nominal, atol=1e-6)
            assert moved == was_perturbed
        winds = {float(obs[OBS_FIELDS["wind_force_n"]][1]) for obs in starts}
        assert len(winds) == 20
    finally:
        e.close()


# ---------------------------------------------------------------- bad input --
@pytest.mark.parametrize("kwargs, match", [
    (dict(wind_level=13), "wind_level"),
    (dict(wind_level=-1), "wind_level"),
    (dict(wind_level=3.5), "wind_level"),
    (dict(wind_level="3"), "wind_level"),
    (dict(reward="sparse"), "reward must be one of"),
    (dict(max_torque_n=3.0), "unknown env setting"),
    (dict(max_torque_nm=-1.0), "max_torque_nm"),
    (dict(physics_timestep_s=0.003), "whole multiple"),
    (dict(render_mode="human"), "render_mode"),
])
def test_bad_settings_raise_a_clear_error(kwargs, match):
    with pytest.raises(ValueError, match=match):
        GustyBipedEnv(**kwargs)


@pytest.mark.parametrize("action, match", [
    (np.zeros(9), r"shape \(10,\)"),
    (np.zeros((1, 10)), r"shape \(10,\)"),
    (np.array([0.0] * 9 + [np.nan]), "NaN"),
    (np.array([np.inf] + [0.0] * 9), "NaN or infinite"),
])
def test_bad_actions_raise_before_stepping_the_physics(env, action, match):
    env.reset(seed=0)
    cid, robot = env.physics_client, env.robot_id
    before = p.getBasePositionAndOrientation(robot, physicsClientId=cid)
    with pytest.raises(ValueError, match=match):
        env.step(action)
    assert p.getBasePositionAndOrientation(robot, physicsClientId=cid) == before
    obs, *_, info = env.step(np.zeros(10, np.float32))
    assert info[K.STEP] == 1  # the bad call did not count as a step


def test_step_before_reset_is_an_error():
    e = GustyBipedEnv(wind_level=0)
    try:
        with pytest.raises(RuntimeError, match="reset"):
            e.step(np.zeros(10, np.float32))
    finally:
        e.close()


def test_importing_gustwind_does_not_import_pybullet():
    import subprocess
    import sys
    code = "import sys, gustwind; print('pybullet' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
    assert gustwind.ENV_ID in gym.registry


def test_a_non_finite_state_ends_the_episode_with_a_reason_and_a_clean_observation(env):
    # A blown-up physics state (here: a NaN joint speed) must not reach a learner: the
    # episode ends, the observation and reward are zeros, and info says why (not a fall).
    env.reset(seed=0)
    env._qd = np.full(10, np.nan)  # as if PyBullet had returned NaN

    def nan_read_state(orig=env._read_state):
        orig()
        env._qd = np.full(10, np.nan)

    env._read_state = nan_read_state
    obs, reward, terminated, truncated, info = env.step(np.zeros(10, np.float32))
    assert terminated and not truncated
    assert info[K.TERMINATION_REASON] == K.TERMINATION_NON_FINITE and info[K.NON_FINITE]
    assert not info[K.FELL]
    assert reward == 0.0 and np.all(obs == 0.0) and np.all(np.isfinite(obs))
