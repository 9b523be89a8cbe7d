"""The env's typed settings: one home per setting, SI units, one-line doc under each field.

The config is grouped by concern (robot, actuator, physics, wind, reward, episode), in the
style of legged_gym; ``make_config(**overrides)`` sets any field by its (project-unique) name,
so ``GustyBipedEnv(max_torque_nm=3.0)`` works without naming the group. Everything the URDF
needs lives in :class:`RobotConfig`; the URDF is generated from it (``gustwind.urdf``).
"""
from __future__ import annotations

import dataclasses
import math
import numbers
from dataclasses import dataclass, field

#: Standard gravity, m/s^2 (one home; the URDF, the torque derivation and physics use it).
GRAVITY_MPS2 = 9.81


@dataclass(frozen=True)
class RobotConfig:
    """Geometry, masses and joints of the paper's 10-joint biped (paper Table 1, MathWorks)."""

    torso_depth_m: float = 0.05
    """Torso box extent along the walking direction (x), m (paper: 50 mm)."""
    torso_width_m: float = 0.08
    """Torso box extent across the walking direction (y), m (paper: 80 mm)."""
    torso_height_m: float = 0.08
    """Torso box height (z), m (paper: 80 mm)."""
    torso_mass_kg: float = 0.16
    """Torso mass, kg (MathWorks: density 500 kg/m^3 x 5x8x8 cm)."""
    hip_lateral_offset_m: float = 0.03
    """Lateral distance of each hip joint from the torso's centre plane, m."""
    thigh_length_m: float = 0.10
    """Thigh (hip to knee) length, m (paper: 100 mm)."""
    shank_length_m: float = 0.10
    """Shank (knee to ankle) length, m (paper: 100 mm)."""
    leg_radius_m: float = 0.0075
    """Radius of the thigh and shank cylinders, m (MathWorks: 0.75 cm)."""
    thigh_mass_kg: float = 0.0088
    """Thigh mass, kg (density 500 kg/m^3 cylinder, MathWorks)."""
    shank_mass_kg: float = 0.0088
    """Shank mass, kg (density 500 kg/m^3 cylinder, MathWorks)."""
    foot_length_m: float = 0.05
    """Foot box length along x, m (paper Table 1: 50 mm square)."""
    foot_width_m: float = 0.05
    """Foot box width along y, m (paper Table 1: 50 mm square)."""
    foot_thickness_m: float = 0.01
    """Foot box thickness, m (MathWorks: 1 cm)."""
    foot_mass_kg: float = 0.025
    """Foot mass, kg (density 1000 kg/m^3 x 5x5x1 cm)."""
    foot_forward_offset_m: float = 0.005
    """How far the foot's centre sits ahead of the ankle axis, m (a little heel behind the ankle)."""
    contact_sphere_radius_m: float = 0.0025
    """Radius of the 4 contact spheres at each foot's bottom corners, m (paper 3.1: 2.5 mm)."""
    joint_link_mass_kg: float = 0.002
    """Mass of each of the 4 small links between the roll and pitch axes (hip, ankle), kg."""
    leg_inertia_floor_kgm2: float = 5e-5
    """Least principal inertia of every leg link, kg m^2. It stands in for the (reflected)
    rotor inertia of a geared joint motor; with the true ~1e-6 inertias per-substep motor
    torques chatter and blow up at 400-800 Hz (reference facts, probe pitfalls)."""
    hip_roll_limit_rad: float = math.radians(80.0)
    """Hard limit of the hip roll joints, +-rad (beyond the 60 deg termination so it can fire)."""
    hip_pitch_limit_rad: float = math.radians(80.0)
    """Hard limit of the hip pitch joints, +-rad."""
    knee_lower_rad: float = math.radians(-10.0)
    """Knee hard lower limit, rad (0 is straight; a little hyperextension allowed)."""
    knee_upper_rad: float = math.radians(80.0)
    """Knee hard upper limit (flexion), rad."""
    ankle_pitch_limit_rad: float = math.radians(80.0)
    """Hard limit of the ankle pitch joints, +-rad."""
    ankle_roll_limit_rad: float = math.radians(80.0)
    """Hard limit of the ankle roll joints, +-rad."""
    joint_damping_nms_per_rad: float = 0.002
    """Passive viscous joint damping, N m s/rad (PyBullet applies it explicitly per substep;
    the motor's back-EMF damping is separate, gustwind.actuator). MathWorks' 1 N m s/rad would be 10 N m at 10 rad/s, 20x this
    robot's torque limit, so it is scaled down."""
    joint_friction_nm: float = 0.0
    """Coulomb joint friction, N m (applied through the joint motor, see gustwind.actuator)."""
    ground_lateral_friction: float = 0.9
    """Foot-ground Coulomb friction coefficient (MathWorks static friction 0.9)."""

    @property
    def leg_length_m(self) -> float:
        """Hip-to-sole length of a straight leg, m."""
        return self.thigh_length_m + self.shank_length_m + self.foot_thickness_m

    @property
    def total_mass_kg(self) -> float:
        """Mass of the whole robot, kg."""
        per_leg = (self.thigh_mass_kg + self.shank_mass_kg + self.foot_mass_kg
                   + 2 * self.joint_link_mass_kg)
        return self.torso_mass_kg + 2 * per_leg


@dataclass(frozen=True)
class ActuatorConfig:
    """The joint motor model: torque limit, torque-speed curve and power limit (docs/env.md)."""

    max_torque_nm: float = 0.45
    """Stall torque per joint, N m; action 1.0 asks for this. About weight x leg length
    (0.245 kg x 9.81 x 0.21 m = 0.50 N m): enough to hold the whole body on a horizontal lever
    of leg length, 8-15x what standing needs; the MathWorks 3 N m (try max_torque_nm=3.0) is
    ~50x and lets a learner hop (issue 2)."""
    no_load_speed_rad_s: float = 10.0
    """Joint speed at which the motor's torque falls to zero, rad/s (linear torque-speed
    curve, gustwind.actuator). Walking a 0.2 m leg near the Froude walk limit (~0.7-1 m/s)
    needs ~4-8 rad/s at the hip; the curve then caps power at 0.45 x 10 / 4 = 1.1 W a joint."""
    actuator_update_substeps: int = 1
    """The torque-speed curve's force limit is re-evaluated every this many physics substeps
    from the joint speeds then. 1 (every substep) follows the curve; coarser updates leave
    joints at rest unbraked between updates (docs/env.md: at 5 a coasting joint brakes 4x
    slower, at 20 (once a control step) speeds oscillate) and measured no faster overall."""


@dataclass(frozen=True)
class PhysicsConfig:
    """PyBullet settings."""

    physics_timestep_s: float = 1.0 / 800.0
    """Physics substep, s. 800 Hz is stable with the 5e-5 kg m^2 leg inertia (probe pitfall)."""
    control_period_s: float = 0.025
    """Control step Ts, s (paper 3.1, MathWorks): one env.step = Ts / physics_timestep_s substeps."""
    solver_iterations: int = 30
    """PyBullet constraint-solver iterations per substep (default 50; 30 costs less, stays stable)."""
    gravity_mps2: float = GRAVITY_MPS2
    """Gravity magnitude, m/s^2 (acts along -z)."""

    @property
    def substeps(self) -> int:
        """Physics substeps per control step."""
        return int(round(self.control_period_s / self.physics_timestep_s))


@dataclass(frozen=True)
class WindConfig:
    """The wind model: Beaufort level -> mean speed, OU gusts, drag on the torso (paper 2.2, 3.3)."""

    wind_direction_rad: float = math.pi / 2
    """Direction the wind blows towards, rad from world +x (the walking direction) about +z;
    pi/2 (default) blows along +y, straight across the path."""
    wind_direction_sigma_rad: float = 0.0
    """OU volatility of the wind direction, rad/sqrt(s); 0 keeps the direction fixed."""
    wind_direction_theta_per_s: float = 0.15
    """OU mean-reversion rate of the wind direction, 1/s (used when direction varies)."""
    gust_theta_per_s: float = 0.15
    """OU mean-reversion rate of the gust speed, 1/s (paper 2.2: theta = 0.15)."""
    gust_sigma: float = 0.3
    """OU volatility of the gust speed, (m/s)/sqrt(s) (paper 2.2: sigma = 0.3)."""
    gust_dt_s: float = 0.025
    """OU time step per control step, s: real time (Ts), so theta is a rate per second and
    lag-50 autocorrelation is exp(-0.15 x 0.025 x 50) = 0.83, significant as in paper Fig. 3."""
    air_density_kgpm3: float = 1.225
    """Air density rho, kg/m^3 (paper 3.3)."""
    drag_coefficient: float = 1.2
    """Drag coefficient Cd of the torso (paper 3.3)."""
    frontal_area_m2: float = 0.0064
    """Frontal area A the drag formula uses, m^2 (paper 3.3: the 80 x 80 mm face)."""
    calibrate_to_table2: bool = True
    """Scale the drag at levels 3-6 so the expected force equals the paper's Table 2 (docs/env.md)."""
    wind_sensor_noise_n: float = 0.0
    """Std of Gaussian noise on the measured wind force in the observation, N."""


@dataclass(frozen=True)
class RewardConfig:
    """Weights of the reward terms; a weight of 0 removes a term (paper 2.5, MathWorks)."""

    # --- reward="standard": MathWorks r = vx - 3 y^2 - 50 zdot^2 + 25 Ts/Tf - 0.02 sum u^2 ---
    std_forward_velocity: float = 1.0
    """Weight of forward speed vx (m/s) in the standard reward."""
    std_lateral_deviation: float = -3.0
    """Weight of y^2 (m^2), lateral offset from the path, in the standard reward."""
    std_vertical_velocity: float = -50.0
    """Weight of zdot^2 ((m/s)^2), torso vertical speed, in the standard reward."""
    std_alive: float = 25.0
    """Weight of Ts/Tf (per-step survival bonus 25 x 0.025/10 = 0.0625) in the standard reward."""
    std_action: float = -0.02
    """Weight of sum of the previous step's actions squared (normalised, in [-1, 1])."""
    # --- reward="reshaped": paper 2.5 ---------------------------------------------------------
    rs_forward_velocity: float = 0.8
    """Weight of forward speed vx (m/s) in the reshaped reward (paper 2.5.1)."""
    rs_vertical_displacement: float = -30.0
    """Weight of dz^2 (m^2) when |dz| exceeds the dead band (paper 2.5.4)."""
    rs_vertical_deadband_m: float = 0.02
    """Dead band of the vertical displacement penalty, m (paper 2.5.4: 2 cm)."""
    rs_action: float = -0.02
    """Weight of sum of the previous step's actions squared (paper 2.5.5; normalised torques)."""
    rs_lateral_deviation: float = -2.0
    """Weight of dy^2 (m^2), lateral offset from the path (paper 2.5.3)."""
    rs_joint_acceleration: float = -0.03
    """Weight of sum of (joint acceleration / joint_accel_unit)^2 (paper 2.5.6)."""
    joint_accel_unit_rad_s2: float = 100.0
    """Unit of joint acceleration in the reshaped penalty, rad/s^2: in rad/s^2 the 0.03 weight
    would make the term ~1e4 a step while walking, so accelerations count in 100 rad/s^2."""
    rs_alive: float = 40.0
    """Weight of Ts/Tf (per-step bonus 40 x 0.025/10 = 0.1) in the reshaped reward (2.5.2)."""


@dataclass(frozen=True)
class EpisodeConfig:
    """Episode length, terminations (paper 3.1), initial perturbations, rendering."""

    episode_duration_s: float = 10.0
    """Tf: the episode is truncated after this time, s (paper 3.1: 400 steps of 0.025 s)."""
    max_joint_angle_rad: float = math.radians(60.0)
    """Terminate when any hip, knee or ankle angle is beyond +-this, rad (paper 3.1: 60 deg)."""
    min_com_height_m: float = 0.1
    """Terminate when the torso centre of mass is below this height, m (paper 3.1)."""
    max_lateral_deviation_m: float = 0.5
    """Terminate when the torso is more than this far off the path (|y|), m (paper 3.1)."""
    init_hip_pitch_rad: float = -0.25
    """Initial hip pitch, rad (negative: thigh forward), a slight crouch."""
    init_knee_rad: float = 0.5
    """Initial knee flexion, rad (well inside the 60 deg termination)."""
    init_ankle_pitch_rad: float = -0.25
    """Initial ankle pitch, rad (keeps the foot flat with the crouch)."""
    init_perturb_probability: float = 0.5
    """Share of episodes that start perturbed (MathWorks: half of them)."""
    init_joint_noise_rad: float = 0.05
    """Perturbed episodes: uniform +- this added to each joint angle, rad."""
    init_velocity_noise_mps: float = 0.1
    """Perturbed episodes: uniform +- this initial torso velocity along x and y, m/s."""
    render_width_px: int = 320
    """Width of rgb_array frames, pixels."""
    render_height_px: int = 240
    """Height of rgb_array frames, pixels."""


@dataclass(frozen=True)
class EnvConfig:
    """Everything the env needs, grouped by concern."""

    wind_level: int = 3
    """Beaufort level of the wind, 0 (calm) .. 12."""
    reward: str = "reshaped"
    """Which reward: "standard" (MathWorks) or "reshaped" (paper 2.5)."""
    robot: RobotConfig = field(default_factory=RobotConfig)
    actuator: ActuatorConfig = field(default_factory=ActuatorConfig)
    physics: PhysicsConfig = field(default_factory=PhysicsConfig)
    wind: WindConfig = field(default_factory=WindConfig)
    rewards: RewardConfig = field(default_factory=RewardConfig)
    episode: EpisodeConfig = field(default_factory=EpisodeConfig)

    @property
    def max_episode_steps(self) -> int:
        """Control steps before truncation (400 by default)."""
        return int(round(self.episode.episode_duration_s / self.physics.control_period_s))


REWARD_NAMES = ("standard", "reshaped")
MAX_WIND_LEVEL = 12

_GROUPS = ("robot", "actuator", "physics", "wind", "rewards", "episode")


def _field_index() -> dict[str, str]:
    """Map each settable field name to its group ('' for top-level)."""
    index: dict[str, str] = {}
    for f in dataclasses.fields(EnvConfig):
        if f.name not in _GROUPS:
            index[f.name] = ""
    for group in _GROUPS:
        group_type = {f.name: f for f in dataclasses.fields(EnvConfig)}[group].default_factory
        for f in dataclasses.fields(group_type):
            if f.name in index:
                raise RuntimeError(f"config field name {f.name!r} is not unique")
            index[f.name] = group
    return index


FIELD_GROUP = _field_index()


def make_config(**overrides) -> EnvConfig:
    """Build an EnvConfig from defaults plus ``overrides`` given by field name.

    Raises ValueError naming an unknown field or a bad value.
    """
    unknown = sorted(set(overrides) - set(FIELD_GROUP))
    if unknown:
        raise ValueError(
            f"unknown env setting(s) {unknown}; valid settings are the fields of "
            f"gustwind.config (e.g. max_torque_nm, wind_direction_rad, physics_timestep_s)")
    top = {k: v for k, v in overrides.items() if FIELD_GROUP[k] == ""}
    groups = {}
    for group in _GROUPS:
        values = {k: v for k, v in overrides.items() if FIELD_GROUP[k] == group}
        default = {f.name: f for f in dataclasses.fields(EnvConfig)}[group].default_factory()
        groups[group] = dataclasses.replace(default, **values)
    config = EnvConfig(**top, **groups)
    validate_config(config)
    return config


def validate_config(config: EnvConfig) -> None:
    """Raise ValueError with the field and the fix for values the env cannot run with."""
    level = config.wind_level
    if isinstance(level, bool) or not isinstance(level, numbers.Integral):
        raise ValueError(f"wind_level must be an integer Beaufort level 0..{MAX_WIND_LEVEL}, "
                         f"got {level!r}")
    if not 0 <= int(level) <= MAX_WIND_LEVEL:
        raise ValueError(f"wind_level must be a Beaufort level 0..{MAX_WIND_LEVEL}, got {level!r}")
    if config.reward not in REWARD_NAMES:
        raise ValueError(f"reward must be one of {list(REWARD_NAMES)}, got {config.reward!r}")
    a = config.actuator
    if not a.max_torque_nm > 0:
        raise ValueError(f"max_torque_nm must be > 0 N m, got {a.max_torque_nm!r}")
    if a.actuator_update_substeps < 1:
        raise ValueError("actuator_update_substeps must be >= 1, got "
                         f"{a.actuator_update_substeps!r}")
    if not a.no_load_speed_rad_s > 0:
        raise ValueError(f"no_load_speed_rad_s must be > 0 rad/s, got {a.no_load_speed_rad_s!r}")
    p = config.physics
    ratio = p.control_period_s / p.physics_timestep_s
    if p.physics_timestep_s <= 0 or abs(ratio - round(ratio)) > 1e-6 or round(ratio) < 1:
        raise ValueError("control_period_s must be a whole multiple of physics_timestep_s, got "
                         f"{p.control_period_s!r} and {p.physics_timestep_s!r}")
    if p.solver_iterations < 1:
        raise ValueError(f"solver_iterations must be >= 1, got {p.solver_iterations!r}")
    if config.wind.gust_theta_per_s <= 0:
        raise ValueError(f"gust_theta_per_s must be > 0 1/s, got {config.wind.gust_theta_per_s!r}")
    e = config.episode
    if not 0.0 <= e.init_perturb_probability <= 1.0:
        raise ValueError("init_perturb_probability must be in [0, 1], got "
                         f"{e.init_perturb_probability!r}")
    if e.episode_duration_s < p.control_period_s:
        raise ValueError("episode_duration_s must be at least one control_period_s, got "
                         f"{e.episode_duration_s!r}")
