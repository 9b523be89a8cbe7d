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
#: The Beaufort level the env, the experiment files and every tool blow at unless told
#: otherwise (the paper's first level, section 3.2): its one home.
DEFAULT_WIND_LEVEL = 3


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
    """How far the foot's centre sits ahead of the ankle axis, m (a little heel behind the ankle;
    MathWorks: -0.01, the foot's centre 1 cm behind the ankle)."""
    hip_forward_offset_m: float = 0.0
    """How far the hip line sits ahead of the torso's centre along x, m (MathWorks: the torso is
    offset x -1 cm from the hip line, so the hips are 1 cm ahead: 0.01)."""
    hip_height_above_torso_bottom_m: float = 0.0
    """Height of the hip line above the torso box's bottom face, m (0: the legs hang from the
    bottom face; MathWorks: the torso is offset z -2 cm from the hip line, read here as its box
    reaching 2 cm below the hips: 0.02)."""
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
    """Foot-ground Coulomb friction coefficient (MathWorks static friction 0.9). PyBullet has
    one coefficient for sticking and sliding where Simscape has two (static 0.9, kinetic 0.7
    above 0.01 m/s); a stance foot sticks, so the static value is the one kept."""
    contact_stiffness_npm: float = 0.0
    """Normal stiffness of each foot contact point, N/m (MathWorks: 500, soft ground); 0 keeps
    PyBullet's rigid contact. Set with contact_damping_nspm through changeDynamics, which
    turns the pair into the solver's ERP/CFM (docs/env.md)."""
    contact_damping_nspm: float = 0.0
    """Normal damping of each foot contact point, N s/m (MathWorks: 50); used with
    contact_stiffness_npm > 0."""
    torso_linear_damping_nspm: float = 0.0
    """World damping on the free torso's linear velocity, N/(m/s) (MathWorks: 1e-3), applied
    as an explicit force once per control step."""
    torso_angular_damping_nmspr: float = 0.0
    """World damping on the free torso's angular velocity, N m/(rad/s) (MathWorks: 5e-2),
    applied as an explicit torque at every physics substep (its time constant on the torso
    alone is ~3 ms, shorter than a control step)."""

    @property
    def leg_length_m(self) -> float:
        """Hip-to-sole length of a straight leg, m."""
        return self.thigh_length_m + self.shank_length_m + self.foot_thickness_m


@dataclass(frozen=True)
class ActuatorConfig:
    """The joint motor model: torque limit, torque-speed curve and power limit (docs/env.md)."""

    max_torque_nm: float = 0.45
    """Stall torque per joint, N m; action 1.0 asks for this. About weight x leg length
    (0.245 kg x 9.81 x 0.21 m = 0.50 N m): enough to hold the whole body on a horizontal lever
    of leg length; docs/env.md compares it with what standing needs and with the MathWorks
    3 N m (try max_torque_nm=3.0; the mathworks profile's)."""
    no_load_speed_rad_s: float = 10.0
    """Joint speed at which the motor's torque falls to zero, rad/s (linear torque-speed
    curve, gustwind.actuator). Walking a 0.2 m leg near the Froude walk limit (~0.7-1 m/s)
    needs ~4-8 rad/s at the hip; the curve then caps power at 0.45 x 10 / 4 = 1.1 W a joint."""
    actuator_update_substeps: int = 1
    """The torque-speed curve's force limit is re-evaluated every this many physics substeps
    from the joint speeds then. 1 (every substep) follows the curve; coarser updates leave
    joints at rest unbraked between updates (docs/env.md says what that does, and that they
    are no faster overall)."""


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
    episode_wind_levels: tuple = ()
    """Beaufort levels each episode's wind is drawn from, uniformly, with the env's seeded
    generator at reset (one policy for every wind); empty: every episode blows at wind_level."""
    episode_wind_directions_rad: tuple = ()
    """Directions (as wind_direction_rad) each episode's wind is drawn from, uniformly, at
    reset; empty: every episode blows towards wind_direction_rad. With
    wind_direction_sigma_rad > 0 the drawn direction wanders during the episode."""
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
    wind_force_scale: float = 1.0
    """Multiplies the wind's force at every level (after the Table 2 calibration, which would
    cancel a change of drag_coefficient): 1 is the level's force; e.g. 0.63 at level 6 blows
    level 5's mean force at level 6's speed and gusts. A curriculum's knob between levels
    (env.settings_curriculum), or a test of a policy in a weaker or stronger wind."""
    level_force_scales: tuple = ()
    """Per-level multipliers of the force, on top of wind_force_scale: entry L multiplies
    level L's (e.g. [1, 1, 1, 1, 1, 0.8, 0.6] blows levels 5 and 6 at 80 % and 60 %); a level
    beyond the list's end, or an empty list, keeps its force. What env.wind_force_adaptive
    sets on the training env runners, level by level (gustrun.adaptive_force)."""


@dataclass(frozen=True)
class RewardConfig:
    """Weights of the reward terms; a weight of 0 removes a term (paper 2.5, MathWorks)."""

    # --- reward="standard": MathWorks' toolbox biped (rlWalkingBipedRobot.slx, "Calculate
    # Reward"): r = vx - 3 y^2 - 50 (z - h)^2 + 25 Ts/Tf - 0.02 sum u_{t-1}^2 ----------------
    std_forward_velocity: float = 1.0
    """Weight of forward speed vx (m/s) in the standard reward."""
    std_lateral_deviation: float = -3.0
    """Weight of y^2 (m^2), lateral offset from the path, in the standard reward."""
    std_vertical_offset: float = -50.0
    """Weight of (z - h)^2 (m^2), the torso's height minus its height at reset, no dead band
    (MathWorks' z-hat), in the standard reward."""
    std_alive: float = 25.0
    """Weight of Ts/Tf (per-step survival bonus 25 x 0.025/10 = 0.0625) in the standard reward."""
    std_action: float = -0.02
    """Weight of sum of the previous step's actions squared (normalised, in [-1, 1])."""
    # --- reward="standard_10joint": MathWorks' 10-joint biped (msra-walking-robot
    # walkingRobotRL3D.slx): r = vx - 1.5 y^2 - 25 (z - h)^2 + 25 Ts/Tf - 0.03 sum u_{t-1}^2 --
    std10_forward_velocity: float = 1.0
    """Weight of forward speed vx (m/s) in the standard_10joint reward."""
    std10_lateral_deviation: float = -1.5
    """Weight of y^2 (m^2) in the standard_10joint reward."""
    std10_vertical_offset: float = -25.0
    """Weight of (z - h)^2 (m^2) in the standard_10joint reward."""
    std10_alive: float = 25.0
    """Weight of Ts/Tf in the standard_10joint reward (0.0625 a step)."""
    std10_action: float = -0.03
    """Weight of sum of the previous step's actions squared in the standard_10joint reward."""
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
    joint_accel_unit_rad_s2: float = 300.0
    """Unit of joint acceleration in the reshaped penalty, rad/s^2 (the paper gives the 0.03
    weight, not the unit). In rad/s^2 the term would be ~1e4 a step while walking; at 100
    rad/s^2 every stepping gait earned less than standing (docs/results/README.md, section
    2); at 300 a stepping gait out-earns standing, random actions still lose ~0.25 a step,
    and the reference TD3 learned to walk with it (reference facts, Peers)."""
    rs_alive: float = 40.0
    """Weight of Ts/Tf (per-step bonus 40 x 0.025/10 = 0.1) in the reshaped reward (2.5.2)."""
    # --- beyond the paper: an optional term of the reshaped reward (0: absent) ---------------
    rs_feet_air_time: float = 0.0
    """Weight of the swing of an alternating step, s: at each touch-down of the other foot
    than the last one (gustwind.gait), min(its time in the air, feet_air_time_cap_s) -
    feet_air_time_threshold_s, else 0 (legged_gym's feet-air-time reward, Rudin et al. 2022,
    counted on alternating steps only). Pays for stepping where moving forward is hard (a
    strong head or side wind); 0, the default, leaves the paper's reward as it is, and the
    term out of the info."""
    feet_air_time_threshold_s: float = 0.05
    """Swings shorter than this cost (the term is negative): shuffles do not pay, s."""
    feet_air_time_cap_s: float = 0.2
    """Swings count up to this long, s: holding a foot up does not pay more."""


@dataclass(frozen=True)
class EpisodeConfig:
    """Episode length, terminations (paper 3.1), initial perturbations, rendering."""

    episode_duration_s: float = 10.0
    """Tf: the episode is truncated after this time, s (paper 3.1: 400 steps of 0.025 s)."""
    max_joint_angle_rad: float = math.radians(60.0)
    """Terminate when any hip, knee or ankle angle is beyond +-this, rad (paper 3.1: 60 deg)."""
    joint_angle_limit_from_start: bool = False
    """Measure that limit from the joint's nominal start angle (the crouch, before any reset
    perturbation) instead of from 0. The paper does not
    say which; with MathWorks' pose the knees start at 51.7 deg, 8 deg from an absolute 60
    (docs/results/README.md section 0: every fall of the reference learner there)."""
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
    init_hip_height_m: float = 0.0
    """If > 0, the start crouch is set by the hip's height above the ankle axis, m, feet under
    the hips and flat (knee 2a, hip and ankle pitch -a, cos a = h / (thigh + shank)); this
    overrides the three init angles (MathWorks: hip height 0.18 m, knee ~52 deg)."""
    init_perturb_probability: float = 0.5
    """Share of episodes that start perturbed (MathWorks: half of them)."""
    init_reset_mode: str = "joint_noise"
    """How a perturbed episode starts: "joint_noise" (uniform joint-angle noise and a torso
    speed) or "split_stance" (MathWorks' walkerResetFcn: the feet placed apart along x and
    outwards along y by inverse kinematics, and in init_velocity_probability of them a
    torso speed)."""
    init_split_x_m: float = 0.05
    """split_stance: the left foot's x offset from its hip is uniform in +- this, m; the right
    foot's is its negative (MathWorks: 5 cm)."""
    init_split_y_m: float = 0.025
    """split_stance: each foot moves outwards by uniform 0..this, m (MathWorks: 2.5 cm)."""
    init_velocity_probability: float = 1.0
    """Share of perturbed episodes that also start with a torso speed (MathWorks: 0.5)."""
    init_joint_noise_rad: float = 0.05
    """Perturbed episodes: uniform +- this added to each joint angle, rad."""
    init_velocity_noise_mps: float = 0.1
    """Perturbed episodes: uniform +- this initial torso velocity along x, m/s (MathWorks 0.05)."""
    init_lateral_velocity_noise_mps: float = -1.0
    """Perturbed episodes: uniform +- this initial torso velocity along y, m/s; negative: the
    same as init_velocity_noise_mps (MathWorks: 0.025)."""
    render_width_px: int = 320
    """Width of rgb_array frames, pixels."""
    render_height_px: int = 240
    """Height of rgb_array frames, pixels."""


@dataclass(frozen=True)
class EnvConfig:
    """Everything the env needs, grouped by concern."""

    profile: str = "mathworks"
    """The dynamics profile the defaults come from: "mathworks" (the default: the paper's
    robot, MathWorks' WalkingRobot parameters; docs/results/README.md section 0 compares how
    variant D learns on each) or "geared" (our first robot: a geared DC motor, rigid ground; the default until
    December 2026, so a stored run or policy whose settings name no profile is geared: see
    LEGACY_PROFILE). Fields given by name override the profile (PROFILES lists what each
    profile sets; the field defaults below are geared's)."""
    wind_level: int = DEFAULT_WIND_LEVEL
    """Beaufort level of the wind, 0 (calm) .. 12 (GustyBipedEnv.set_wind_level changes it)."""
    reward: str = "reshaped"
    """Which reward: "standard" (MathWorks' toolbox biped), "standard_10joint" (MathWorks'
    10-joint biped's weights) or "reshaped" (paper 2.5); docs/env.md gives each."""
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


#: The profile of env settings stored before ``profile`` defaulted to "mathworks" (trial
#: specs and exported policies that name no profile were made on it).
LEGACY_PROFILE = "geared"


def stored_env_settings(spec: dict) -> dict:
    """The env settings of a stored run: a trial spec or an exported policy's metadata
    (``{"env": {"settings": {...}}}``). One written before the profile was recorded
    names none and was made on LEGACY_PROFILE, the default then."""
    settings = dict((spec.get("env") or {}).get("settings") or {})
    settings.setdefault("profile", LEGACY_PROFILE)
    return settings


REWARD_NAMES = ("standard", "standard_10joint", "reshaped")
#: WindConfig fields that draw each episode's wind at reset (domain randomisation); tests,
#: which fix the wind they blow, leave them out.
RANDOMISED_WIND_FIELDS = ("episode_wind_levels", "episode_wind_directions_rad")
RESET_MODES = ("joint_noise", "split_stance")

#: Field values of each dynamics profile; fields not listed keep the dataclass defaults.
#: "mathworks" is MathWorks' Simscape WalkingRobot (robotParametersRL.m, walkerResetFcn), the
#: robot the paper trained; docs/env.md says how each item is translated to PyBullet.
PROFILES: dict[str, dict] = {
    "geared": {},
    "mathworks": {
        # A full action is 3 N m; the 1 N m s/rad joint damping is the motor's speed term
        # (torque = 3 a - 1 omega), solved implicitly by PyBullet's velocity motor
        # (gustwind.actuator), so no passive damping is added on top.
        "max_torque_nm": 3.0,
        "no_load_speed_rad_s": 3.0,
        "joint_damping_nms_per_rad": 0.0,
        # Soft ground: 500 N/m, 50 N s/m per contact point; friction 0.9 (static).
        "contact_stiffness_npm": 500.0,
        "contact_damping_nspm": 50.0,
        "ground_lateral_friction": 0.9,
        # World damping on the free torso.
        "torso_linear_damping_nspm": 1e-3,
        "torso_angular_damping_nmspr": 5e-2,
        # Geometry: foot 5 x 4 x 1 cm at density 1000 (20 g), centred 1 cm behind the
        # ankle; torso offset x -1 cm, z -2 cm from the hip line.
        "foot_width_m": 0.04,
        "foot_mass_kg": 0.02,
        "foot_forward_offset_m": -0.01,
        "hip_forward_offset_m": 0.01,
        "hip_height_above_torso_bottom_m": 0.02,
        # Start: hips 18 cm above the ankles; walkerResetFcn's split stance in half the
        # episodes, and a torso speed in half of those.
        "init_hip_height_m": 0.18,
        "init_reset_mode": "split_stance",
        "init_perturb_probability": 0.5,
        "init_split_x_m": 0.05,
        "init_split_y_m": 0.025,
        "init_velocity_probability": 0.5,
        "init_velocity_noise_mps": 0.05,
        "init_lateral_velocity_noise_mps": 0.025,
        # The paper's 60 deg joint termination, measured from the start pose: MathWorks' knees
        # start at 51.7 deg, 8 deg from an absolute 60 (docs/env.md: what that did).
        "joint_angle_limit_from_start": True,
    },
}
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


def parse_settings(items) -> dict:
    """Env settings from command-line ``NAME=VALUE`` strings (the tools' ``--set``): the value
    is read as JSON where it parses (``300``, ``true``, ``0.5``), else kept as a string.
    Raises ValueError for an item without ``=``; make_config then checks names and values."""
    import json

    out = {}
    for item in items or []:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise ValueError(f"--set {item!r}: expected NAME=VALUE, e.g. joint_accel_unit_rad_s2=300")
        try:
            out[key] = json.loads(value)
        except json.JSONDecodeError:
            out[key] = value
    return out


#: The settings env.settings_curriculum may change during training (GustyBipedEnv.
#: set_wind_settings): the wind's, which the env reads afresh at every reset, but the levels
#: drawn, which are env.wind_curriculum's.
CURRICULUM_SETTINGS = tuple(f.name for f in dataclasses.fields(WindConfig)
                            if f.name != "episode_wind_levels")


#: Every settable field's default by name (FIELD_GROUP's fields of a default EnvConfig).
_DEFAULTS = (lambda c: {name: getattr(getattr(c, group) if group else c, name)
                        for name, group in FIELD_GROUP.items()})(EnvConfig())


def _check_number(name: str, value) -> None:
    """A numeric setting given something else (a string, a list, a bool) is an error that
    names it, not a TypeError deep in the simulator."""
    default = _DEFAULTS.get(name)
    if isinstance(default, bool) or not isinstance(default, (int, float)):
        return
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ValueError(f"{name} must be a number, got {value!r}")


def make_config(**overrides) -> EnvConfig:
    """Build an EnvConfig from the defaults of ``profile`` (PROFILES) plus ``overrides`` given
    by field name.

    Raises ValueError naming an unknown field or a bad value.
    """
    profile = overrides.get("profile", EnvConfig.profile)
    if profile not in PROFILES:
        raise ValueError(f"profile must be one of {sorted(PROFILES)}, got {profile!r}")
    overrides = {**PROFILES[profile], **overrides}
    unknown = sorted(set(overrides) - set(FIELD_GROUP))
    if unknown:
        raise ValueError(
            f"unknown env setting(s) {unknown}; valid settings are the fields of "
            f"gustwind.config (e.g. max_torque_nm, wind_direction_rad, physics_timestep_s)")
    for name, value in overrides.items():
        _check_number(name, value)
    top = {k: v for k, v in overrides.items() if FIELD_GROUP[k] == ""}
    groups = {}
    for group in _GROUPS:
        values = {k: v for k, v in overrides.items() if FIELD_GROUP[k] == group}
        default = {f.name: f for f in dataclasses.fields(EnvConfig)}[group].default_factory()
        groups[group] = dataclasses.replace(default, **values)
    config = EnvConfig(**top, **groups)
    validate_config(config)
    return config


def check_wind_level(level, name: str = "wind_level") -> int:
    """``level`` as an int, or ValueError naming ``name`` and the valid range: the one check of
    a wind level (the env, the experiment schema and ``gustwind evaluate`` call it)."""
    if isinstance(level, bool) or not isinstance(level, numbers.Integral):
        raise ValueError(f"{name} must be an integer Beaufort level 0..{MAX_WIND_LEVEL}, "
                         f"got {level!r}")
    if not 0 <= int(level) <= MAX_WIND_LEVEL:
        raise ValueError(f"{name} must be a Beaufort level 0..{MAX_WIND_LEVEL}, got {level!r}")
    return int(level)


def add_wind_level_option(parser, *, nargs=None, default=DEFAULT_WIND_LEVEL,
                          help: str = "Beaufort wind level 0..12") -> None:
    """The one spelling of every tool's wind-level flag, ``--wind-level L`` (``nargs="+"``:
    several levels), default :data:`DEFAULT_WIND_LEVEL`; a bad level is argparse's one-line
    error naming the flag and the range."""
    import argparse

    def level(text: str) -> int:
        try:
            return check_wind_level(int(text), "--wind-level")
        except ValueError as e:
            raise argparse.ArgumentTypeError(str(e)) from None

    shown = default if not isinstance(default, (list, tuple)) else " ".join(map(str, default))
    parser.add_argument("--wind-level", type=level, nargs=nargs, default=default,
                        help=f"{help} (default {shown})")


def validate_config(config: EnvConfig) -> None:
    """Raise ValueError with the field and the fix for values the env cannot run with."""
    check_wind_level(config.wind_level)
    if config.profile not in PROFILES:
        raise ValueError(f"profile must be one of {sorted(PROFILES)}, got {config.profile!r}")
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
    w = config.wind
    try:
        for level in w.episode_wind_levels:
            check_wind_level(level, "episode_wind_levels")
        directions = [float(d) for d in w.episode_wind_directions_rad]
    except (TypeError, ValueError) as e:
        raise ValueError(f"{e}; episode_wind_levels must be a list of Beaufort levels, e.g. "
                         "[0, 3, 6], and episode_wind_directions_rad a list of angles in rad")
    if not all(math.isfinite(d) for d in directions):
        raise ValueError(f"episode_wind_directions_rad must be finite angles in rad, got "
                         f"{list(w.episode_wind_directions_rad)!r}")
    rw = config.rewards
    if not math.isfinite(rw.rs_feet_air_time):
        raise ValueError(f"rs_feet_air_time must be finite, got {rw.rs_feet_air_time!r}")
    if not 0 <= rw.feet_air_time_threshold_s <= rw.feet_air_time_cap_s < math.inf:
        raise ValueError("feet_air_time_threshold_s and feet_air_time_cap_s must satisfy 0 <= "
                         f"threshold <= cap (s), got {rw.feet_air_time_threshold_s!r} and "
                         f"{rw.feet_air_time_cap_s!r}")
    if not 0 <= config.wind.wind_force_scale < math.inf:
        raise ValueError("wind_force_scale must be a finite number >= 0 (1: the level's force), "
                         f"got {config.wind.wind_force_scale!r}")
    scales = config.wind.level_force_scales
    if (not isinstance(scales, (list, tuple)) or len(scales) > MAX_WIND_LEVEL + 1
            or not all(isinstance(v, numbers.Real) and not isinstance(v, bool)
                       and 0 <= v < math.inf for v in scales)):
        raise ValueError("level_force_scales must be a list of at most "
                         f"{MAX_WIND_LEVEL + 1} finite numbers >= 0, entry L level L's force "
                         f"multiplier (e.g. [1, 1, 1, 1, 1, 0.8, 0.6]), got {scales!r}")
    if not config.wind.gust_sigma >= 0:
        raise ValueError(f"gust_sigma must be >= 0 (m/s)/sqrt(s), got {config.wind.gust_sigma!r}")
    if config.wind.gust_theta_per_s <= 0:
        raise ValueError(f"gust_theta_per_s must be > 0 1/s, got {config.wind.gust_theta_per_s!r}")
    r = config.robot
    for name in ("contact_stiffness_npm", "contact_damping_nspm", "torso_linear_damping_nspm",
                 "torso_angular_damping_nmspr"):
        if not getattr(r, name) >= 0:
            raise ValueError(f"{name} must be >= 0, got {getattr(r, name)!r}")
    if r.contact_stiffness_npm > 0 and not r.contact_damping_nspm > 0:
        raise ValueError("contact_damping_nspm must be > 0 when contact_stiffness_npm is set "
                         f"(PyBullet needs both), got {r.contact_damping_nspm!r}")
    e = config.episode
    if e.init_reset_mode not in RESET_MODES:
        raise ValueError(f"init_reset_mode must be one of {list(RESET_MODES)}, got "
                         f"{e.init_reset_mode!r}")
    if not 0.0 <= e.init_velocity_probability <= 1.0:
        raise ValueError("init_velocity_probability must be in [0, 1], got "
                         f"{e.init_velocity_probability!r}")
    if e.init_hip_height_m > 0 and not (
            e.init_hip_height_m < r.thigh_length_m + r.shank_length_m):
        raise ValueError("init_hip_height_m must be below thigh_length_m + shank_length_m "
                         f"(a straight leg), got {e.init_hip_height_m!r}")
    if not 0.0 <= e.init_perturb_probability <= 1.0:
        raise ValueError("init_perturb_probability must be in [0, 1], got "
                         f"{e.init_perturb_probability!r}")
    if e.episode_duration_s < p.control_period_s:
        raise ValueError("episode_duration_s must be at least one control_period_s, got "
                         f"{e.episode_duration_s!r}")
