"""The biped's left-right mirror symmetry: the reflection y -> -y of an observation and an action.

The robot, its start pose, its terminations and both rewards are symmetric under the
reflection through the walking plane (x-z): a state mirrored, driven by the mirrored
actions, in the mirrored wind, goes through the mirrored states and earns the same rewards.
So every transition (s, a, r, s') the env gives has a twin (M s, M a, r, M s') that it could
have given, and a learner may train on both (symmetric data augmentation: Abdolhosseini et
al. 2019, "On learning symmetric locomotion"; Mittal et al. 2024): a crosswind from the left
teaches the crosswind from the right.

The reflection, field by field (:data:`gustwind.env.OBS_FIELDS`):

- torso y, the y components of the torso's and the wind force's vectors: negated;
- torso roll and yaw and the roll and yaw rates: negated (pitch and the pitch rate kept);
- the legs swapped, left for right (:data:`gustwind.urdf.JOINT_NAMES`), their roll joints
  (hip and ankle roll, axes along x) negated and their pitch joints (axes along y) kept; the
  joint angles, the joint speeds, the previous action and the action alike.

:func:`mirror_observation` and :func:`mirror_action` take any leading batch shape. numpy only.
"""
from __future__ import annotations

import numpy as np

from gustwind.env import N_JOINTS, OBS_DIM, OBS_FIELDS
from gustwind.urdf import JOINT_NAMES

ROLL_JOINTS = ("hip_roll", "ankle_roll")


def _joint_map() -> tuple[np.ndarray, np.ndarray]:
    """(source index, sign) for each joint of the mirrored vector."""
    index = {name: i for i, name in enumerate(JOINT_NAMES)}
    source, sign = [], []
    for name in JOINT_NAMES:
        side, joint = name.split("_", 1)
        other = {"left": "right", "right": "left"}[side]
        source.append(index[f"{other}_{joint}"])
        sign.append(-1.0 if joint in ROLL_JOINTS else 1.0)
    return np.array(source), np.array(sign, np.float32)


def _observation_map() -> tuple[np.ndarray, np.ndarray]:
    """(source index, sign) for each entry of the mirrored observation."""
    source = np.arange(OBS_DIM)
    sign = np.ones(OBS_DIM, np.float32)
    flips = {"torso_y_m": (0,), "torso_velocity_mps": (1,), "torso_roll_pitch_yaw_rad": (0, 2),
             "torso_angular_velocity_rad_s": (0, 2), "wind_force_n": (1,)}
    for field, entries in flips.items():
        start = OBS_FIELDS[field].start
        for k in entries:
            sign[start + k] = -1.0
    joint_source, joint_sign = _joint_map()
    for field in ("joint_angles_rad", "joint_velocities_rad_s", "previous_action"):
        start = OBS_FIELDS[field].start
        source[start:start + len(JOINT_NAMES)] = start + joint_source
        sign[start:start + len(JOINT_NAMES)] = joint_sign
    return source, sign


OBS_SOURCE, OBS_SIGN = _observation_map()
ACTION_SOURCE, ACTION_SIGN = _joint_map()
assert ACTION_SOURCE.size == N_JOINTS


def mirror_observation(obs: np.ndarray) -> np.ndarray:
    """The observation of the mirrored state (last axis the 44 entries)."""
    return obs[..., OBS_SOURCE] * OBS_SIGN


def mirror_action(action: np.ndarray) -> np.ndarray:
    """The mirrored action (last axis the 10 joints)."""
    return action[..., ACTION_SOURCE] * ACTION_SIGN


def mirror_maps() -> dict[str, list]:
    """The reflection as plain lists (a learner's ``mirror_maps``: algos never import the env):
    entry i of the mirrored vector is ``sign[i] * x[source[i]]``."""
    return {"obs_source": OBS_SOURCE.tolist(), "obs_sign": OBS_SIGN.tolist(),
            "action_source": ACTION_SOURCE.tolist(), "action_sign": ACTION_SIGN.tolist()}
