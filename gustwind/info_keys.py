"""Names of the keys the biped env puts in each step's ``info`` dict.

Pure constants, importable without PyBullet, so that ``algos`` and the experiment runner
can read env facts (wind force, falls, gait) without depending on the physics.

Units are SI and in the key names. Per-step keys describe the state after the step;
``EPISODE_*`` keys are running values over the episode so far (their value at the last
step of an episode is the episode's figure).
"""

# --- wind -------------------------------------------------------------------------------
#: Magnitude of the wind drag force on the torso this step, newtons (float). This is what
#: the robot's wind-force sensor measures and what adaptive exploration reads (paper 2.6).
WIND_FORCE_N = "wind_force_n"
#: Wind drag force vector on the torso, world frame, newtons (np.ndarray shape (3,)).
WIND_FORCE_VEC_N = "wind_force_vec_n"
#: Wind speed at the torso this step, m/s (float).
WIND_SPEED_MPS = "wind_speed_mps"
#: Direction the wind blows towards, rad from world +x about +z (pi/2: across the path) (float).
WIND_DIRECTION_RAD = "wind_direction_rad"
#: The episode's Beaufort wind level, 0..12 (int).
WIND_LEVEL = "wind_level"

# --- progress along the path -----------------------------------------------------------------
#: Forward distance walked since reset along the path (world +x), metres (float).
DISTANCE_M = "distance_m"
#: Signed lateral deviation of the torso from the path (world y), metres (float).
LATERAL_DEVIATION_M = "lateral_deviation_m"
#: Forward speed of the torso this step, m/s (float).
FORWARD_SPEED_MPS = "forward_speed_mps"
#: Mean forward speed over the episode so far (distance / elapsed time), m/s (float).
EPISODE_MEAN_FORWARD_SPEED_MPS = "episode_mean_forward_speed_mps"
#: Torso (centre of mass) height above the ground, metres (float).
COM_HEIGHT_M = "com_height_m"

# --- how the episode ended --------------------------------------------------------------------
#: True when the episode terminated because the robot fell (any paper 3.1 termination).
FELL = "fell"
#: Why the episode ended: one of the TERMINATION_* values below, or "" while it runs.
TERMINATION_REASON = "termination_reason"
TERMINATION_NONE = ""
TERMINATION_JOINT_ANGLE = "joint_angle"     # a hip, knee or ankle angle beyond the limit
TERMINATION_COM_LOW = "com_low"             # centre of mass below the height limit
TERMINATION_OFF_PATH = "off_path"           # more than the allowed distance off the path
TERMINATION_TIME_LIMIT = "time_limit"       # 10 s elapsed (truncation, not a fall)
TERMINATION_NON_FINITE = "non_finite"       # the physics, the reward or the wind gave NaN/inf
#: True when the episode ended because a state, reward or wind value was NaN or infinite (bool).
NON_FINITE = "non_finite"
#: The control step index within the episode (0-based count of steps taken so far, int).
STEP = "step"

# --- gait: what tells walking from hopping, leaping or diving ---------------------------------
#: Whether the left / right foot touches the ground after this step (bool).
LEFT_FOOT_CONTACT = "left_foot_contact"
RIGHT_FOOT_CONTACT = "right_foot_contact"
#: Fraction of the episode's steps so far with neither foot on the ground (float in [0, 1]).
EPISODE_FLIGHT_FRACTION = "episode_flight_fraction"
#: Number of alternating steps so far: touch-downs of a foot other than the last one that
#: touched down (int). Hopping on two feet or one foot scores 0.
EPISODE_ALTERNATING_STEPS = "episode_alternating_steps"

# --- reward terms -----------------------------------------------------------------------------
#: Prefix of the per-term reward keys: info[REWARD_TERM_PREFIX + name] is that term's signed
#: contribution to this step's reward (already weighted), e.g. "reward/forward_velocity".
REWARD_TERM_PREFIX = "reward/"

ALL_STEP_KEYS = (
    WIND_FORCE_N, WIND_FORCE_VEC_N, WIND_SPEED_MPS, WIND_DIRECTION_RAD, WIND_LEVEL, DISTANCE_M, LATERAL_DEVIATION_M,
    FORWARD_SPEED_MPS, EPISODE_MEAN_FORWARD_SPEED_MPS, COM_HEIGHT_M, FELL, NON_FINITE, TERMINATION_REASON,
    STEP, LEFT_FOOT_CONTACT, RIGHT_FOOT_CONTACT, EPISODE_FLIGHT_FRACTION,
    EPISODE_ALTERNATING_STEPS,
)
