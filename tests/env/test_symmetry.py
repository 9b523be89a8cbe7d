"""gustwind.symmetry: the left-right reflection of an observation and an action is the
simulator's own (mirrored actions in the mirrored wind give the mirrored states)."""
import numpy as np

from gustwind import symmetry as S
from gustwind.env import OBS_DIM, OBS_FIELDS, GustyBipedEnv


def test_the_reflection_is_an_involution_that_flips_the_lateral_entries():
    rng = np.random.default_rng(0)
    obs = rng.normal(size=(5, OBS_DIM)).astype(np.float32)
    action = rng.uniform(-1, 1, size=(5, 10)).astype(np.float32)
    assert np.array_equal(S.mirror_observation(S.mirror_observation(obs)), obs)
    assert np.array_equal(S.mirror_action(S.mirror_action(action)), action)
    m = S.mirror_observation(obs)
    y, z = OBS_FIELDS["torso_y_m"].start, OBS_FIELDS["torso_z_m"].start
    fx, fy = OBS_FIELDS["wind_force_n"].start, OBS_FIELDS["wind_force_n"].start + 1
    assert np.array_equal(m[:, y], -obs[:, y]) and np.array_equal(m[:, z], obs[:, z])
    assert np.array_equal(m[:, fy], -obs[:, fy]) and np.array_equal(m[:, fx], obs[:, fx])
    # left hip roll <- -(right hip roll); left knee <- right knee (JOINT_NAMES' order)
    assert np.array_equal(S.mirror_action(action)[:, 0], -action[:, 5])
    assert np.array_equal(S.mirror_action(action)[:, 2], action[:, 7])
    maps = S.mirror_maps()
    assert np.array_equal(np.asarray(maps["obs_sign"])[None] * obs[:, maps["obs_source"]], m)


def _trajectories(level, mirror_action, steps=10):
    """10 steps of small random torques from the symmetric start pose, crosswind to +y, and
    their mirror (``mirror_action``) with the wind to -y: the two envs' observations."""
    kw = dict(profile="mathworks", init_perturb_probability=0.0)
    left = GustyBipedEnv(wind_level=level, wind_direction_rad=np.pi / 2, **kw)
    right = GustyBipedEnv(wind_level=level, wind_direction_rad=-np.pi / 2, **kw)
    left.reset(seed=3)
    right.reset(seed=3)
    rng = np.random.default_rng(0)
    a_obs, b_obs = [], []
    for _ in range(steps):
        a = (rng.uniform(-1, 1, 10) * 0.1).astype(np.float32)
        a_obs.append(left.step(a)[0])
        b_obs.append(right.step(mirror_action(a))[0])
    left.close()
    right.close()
    return np.array(a_obs), np.array(b_obs)


def test_mirrored_actions_in_the_mirrored_wind_give_the_mirrored_states():
    """PyBullet's contacts are not exactly symmetric (the same zero action moves the two legs
    a little differently), so the check is relative: the reflection's error is several times
    smaller than a reflection with the roll joints' or the observation's signs left out."""
    for level in (0, 5):
        a, b = _trajectories(level, S.mirror_action)
        err = np.abs(S.mirror_observation(a) - b).mean()
        unsigned_obs = np.abs(a[..., S.OBS_SOURCE] - b).mean()
        a2, b2 = _trajectories(level, lambda x: x[..., S.ACTION_SOURCE])  # roll signs kept
        unsigned_roll = np.abs(S.mirror_observation(a2) - b2).mean()
        assert err < 0.3 * unsigned_obs and err < 0.3 * unsigned_roll, (level, err, unsigned_obs,
                                                                         unsigned_roll)
