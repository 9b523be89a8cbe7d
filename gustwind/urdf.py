"""Generate the biped's URDF from a :class:`~gustwind.config.RobotConfig`.

Layout (paper Figs. 4-5, reference facts): a torso box (the base) and two legs, each with five
revolute joints in the order hip roll (x axis), hip pitch (y), knee (y), ankle pitch (y),
ankle roll (x). Pitch joints turn about +y: a positive angle swings the part below backwards
(hip extension, knee flexion, toe up ... see docs/env.md). Each foot collides with the ground
only through 4 small spheres at its bottom corners (paper 3.1); its box is visual only.
"""
from __future__ import annotations

import hashlib
import os
import tempfile

from gustwind.config import RobotConfig

#: Joint names in action / observation order: left leg then right leg.
JOINT_NAMES = tuple(
    f"{side}_{joint}"
    for side in ("left", "right")
    for joint in ("hip_roll", "hip_pitch", "knee", "ankle_pitch", "ankle_roll")
)
#: Link (= child of joint) names in the same order; the feet are the last link of each leg.
LINK_NAMES = tuple(
    f"{side}_{link}"
    for side in ("left", "right")
    for link in ("hip", "thigh", "shank", "ankle", "foot")
)
FOOT_LINK_NAMES = ("left_foot", "right_foot")


def _inertial(mass: float, ixx: float, iyy: float, izz: float, floor: float,
              xyz=(0.0, 0.0, 0.0)) -> str:
    ixx, iyy, izz = (max(v, floor) for v in (ixx, iyy, izz))
    x, y, z = xyz
    return (f'<inertial><origin xyz="{x:.6g} {y:.6g} {z:.6g}"/><mass value="{mass:.6g}"/>'
            f'<inertia ixx="{ixx:.6g}" iyy="{iyy:.6g}" izz="{izz:.6g}" ixy="0" ixz="0" iyz="0"/>'
            f'</inertial>')


def _cylinder_link(name: str, length: float, radius: float, mass: float, floor: float) -> str:
    ixx = mass * (3 * radius ** 2 + length ** 2) / 12.0
    izz = mass * radius ** 2 / 2.0
    origin = f'<origin xyz="0 0 {-length / 2:.6g}"/>'
    geom = f'<geometry><cylinder length="{length:.6g}" radius="{radius:.6g}"/></geometry>'
    return (f'<link name="{name}">{_inertial(mass, ixx, ixx, izz, floor, (0, 0, -length / 2))}'
            f'<visual>{origin}{geom}<material name="leg"/></visual>'
            f'<collision>{origin}{geom}</collision></link>')


def _foot_link(name: str, c: RobotConfig) -> str:
    lx, ly, lz = c.foot_length_m, c.foot_width_m, c.foot_thickness_m
    m = c.foot_mass_kg
    cx, cz = c.foot_forward_offset_m, -lz / 2
    ixx, iyy, izz = m * (ly ** 2 + lz ** 2) / 12, m * (lx ** 2 + lz ** 2) / 12, m * (
        lx ** 2 + ly ** 2) / 12
    r = c.contact_sphere_radius_m
    spheres = "".join(
        f'<collision><origin xyz="{cx + sx * (lx / 2 - r):.6g} {sy * (ly / 2 - r):.6g} '
        f'{-lz + r:.6g}"/><geometry><sphere radius="{r:.6g}"/></geometry></collision>'
        for sx in (1, -1) for sy in (1, -1))
    return (f'<link name="{name}">'
            f'{_inertial(m, ixx, iyy, izz, c.leg_inertia_floor_kgm2, (cx, 0, cz))}'
            f'<visual><origin xyz="{cx:.6g} 0 {cz:.6g}"/><geometry><box size="{lx:.6g} '
            f'{ly:.6g} {lz:.6g}"/></geometry><material name="foot"/></visual>{spheres}</link>')


def _joint(name: str, parent: str, child: str, axis: str, xyz, lower: float, upper: float,
           c: RobotConfig) -> str:
    x, y, z = xyz
    return (f'<joint name="{name}" type="revolute"><parent link="{parent}"/>'
            f'<child link="{child}"/><origin xyz="{x:.6g} {y:.6g} {z:.6g}"/>'
            f'<axis xyz="{axis}"/><limit lower="{lower:.6g}" upper="{upper:.6g}" '
            f'effort="1000" velocity="1000"/>'
            f'<dynamics damping="{c.joint_damping_nms_per_rad:.6g}" friction="0"/></joint>')


def urdf_text(c: RobotConfig) -> str:
    """The URDF document for robot settings ``c``."""
    m = c.torso_mass_kg
    dx, dy, dz = c.torso_depth_m, c.torso_width_m, c.torso_height_m
    torso_inertia = _inertial(m, m * (dy ** 2 + dz ** 2) / 12, m * (dx ** 2 + dz ** 2) / 12,
                              m * (dx ** 2 + dy ** 2) / 12, 0.0)
    box = f'<geometry><box size="{dx:.6g} {dy:.6g} {dz:.6g}"/></geometry>'
    parts = [
        '<?xml version="1.0"?>',
        '<robot name="gustwind_biped">',
        '<material name="torso"><color rgba="0.2 0.4 0.8 1"/></material>',
        '<material name="leg"><color rgba="0.7 0.7 0.7 1"/></material>',
        '<material name="foot"><color rgba="0.8 0.3 0.2 1"/></material>',
        f'<link name="torso">{torso_inertia}<visual>{box}<material name="torso"/></visual>'
        f'<collision>{box}</collision></link>',
    ]
    floor = c.leg_inertia_floor_kgm2
    jm = c.joint_link_mass_kg
    for side, sign in (("left", 1.0), ("right", -1.0)):
        hip_xyz = (c.hip_forward_offset_m, sign * c.hip_lateral_offset_m,
                   -dz / 2 + c.hip_height_above_torso_bottom_m)
        parts += [
            _joint(f"{side}_hip_roll", "torso", f"{side}_hip", "1 0 0", hip_xyz,
                   -c.hip_roll_limit_rad, c.hip_roll_limit_rad, c),
            f'<link name="{side}_hip">{_inertial(jm, 0, 0, 0, floor)}</link>',
            _joint(f"{side}_hip_pitch", f"{side}_hip", f"{side}_thigh", "0 1 0", (0, 0, 0),
                   -c.hip_pitch_limit_rad, c.hip_pitch_limit_rad, c),
            _cylinder_link(f"{side}_thigh", c.thigh_length_m, c.leg_radius_m, c.thigh_mass_kg,
                           floor),
            _joint(f"{side}_knee", f"{side}_thigh", f"{side}_shank", "0 1 0",
                   (0, 0, -c.thigh_length_m), c.knee_lower_rad, c.knee_upper_rad, c),
            _cylinder_link(f"{side}_shank", c.shank_length_m, c.leg_radius_m, c.shank_mass_kg,
                           floor),
            _joint(f"{side}_ankle_pitch", f"{side}_shank", f"{side}_ankle", "0 1 0",
                   (0, 0, -c.shank_length_m), -c.ankle_pitch_limit_rad, c.ankle_pitch_limit_rad,
                   c),
            f'<link name="{side}_ankle">{_inertial(jm, 0, 0, 0, floor)}</link>',
            _joint(f"{side}_ankle_roll", f"{side}_ankle", f"{side}_foot", "1 0 0", (0, 0, 0),
                   -c.ankle_roll_limit_rad, c.ankle_roll_limit_rad, c),
            _foot_link(f"{side}_foot", c),
        ]
    parts.append("</robot>")
    return "\n".join(parts)


def write_urdf(c: RobotConfig) -> str:
    """Write the URDF for ``c`` to a per-settings cache file and return its path.

    PyBullet loads URDFs from files only; the file name carries a hash of the text, so envs
    with the same settings share one file and different settings never collide.
    """
    text = urdf_text(c)
    digest = hashlib.sha256(text.encode()).hexdigest()[:16]
    directory = os.path.join(tempfile.gettempdir(), f"gustwind-urdf-{os.getuid()}")
    os.makedirs(directory, exist_ok=True)
    path = os.path.join(directory, f"biped-{digest}.urdf")
    if not os.path.exists(path):
        tmp = f"{path}.{os.getpid()}.tmp"
        with open(tmp, "w") as fh:
            fh.write(text)
        os.replace(tmp, path)
    return path
