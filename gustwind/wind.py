"""Wind: Beaufort level -> mean speed, OU gusts around it, drag force on the torso.

Paper 2.2 (OU process) and 3.3 (drag F = 1/2 rho A Cd v^2, Table 2). The wind speed at the
torso is v(t) = max(0, v_mean(level) + X(t)) with X an OU process (theta 0.15 1/s, sigma 0.3,
stepped once per control step in real time), and the force points along the wind direction
(default across the walking direction, +y).

Calibration (docs/env.md): Table 2's forces do not follow v^2 (from level 3 to 6 the speed
grows 2.84x but the force only 5.35x, about v^1.6), so no single area reproduces all four.
With ``calibrate_to_table2`` the drag at levels 3-6 is scaled by a per-level factor so that
the expected force, 1/2 rho A Cd (v_mean^2 + sigma^2 / (2 theta)) x factor, equals Table 2
(factors 1.49, 1.22, 1.08, 1.00); other levels use the plain formula (factor 1).
``wind_force_scale`` multiplies the force after that (1: the level's).
"""
from __future__ import annotations

import math

import numpy as np

from gustwind.config import MAX_WIND_LEVEL, WindConfig, check_wind_level
from gustwind.ou import OrnsteinUhlenbeck

#: Paper Table 2: Beaufort level -> (mean wind speed m/s, average force on the robot N).
TABLE2 = {3: (4.31, 0.132), 4: (6.67, 0.257), 5: (9.31, 0.442), 6: (12.22, 0.706)}


#: OU volatility of the ``wandering`` direction, rad/sqrt(s): with the default 0.15/s mean
#: reversion its stationary spread is 0.5 / sqrt(2 x 0.15) = 0.9 rad about the crosswind.
WANDER_SIGMA_RAD = 0.5
#: Named wind directions, by where the wind blows to with the walker facing +x, and the env
#: settings (WindConfig fields) of each: the robustness map's columns and the checkpoint
#: tests' ``test_wind_directions``. A fixed direction holds still (sigma 0) whatever wander
#: the policy trained with: a policy's settings go under these.
WIND_DIRECTIONS: dict[str, dict] = {
    "to_left": {"wind_direction_rad": math.pi / 2,        # +y, the env's default crosswind
                "wind_direction_sigma_rad": 0.0},
    "to_right": {"wind_direction_rad": -math.pi / 2, "wind_direction_sigma_rad": 0.0},
    "head": {"wind_direction_rad": math.pi, "wind_direction_sigma_rad": 0.0},  # against the walk
    "tail": {"wind_direction_rad": 0.0, "wind_direction_sigma_rad": 0.0},      # with it
    "wandering": {"wind_direction_rad": math.pi / 2, "wind_direction_sigma_rad": WANDER_SIGMA_RAD},
}


def beaufort_mean_speed_mps(level: int) -> float:
    """Mean wind speed of a Beaufort level, m/s.

    Levels 3-6 take the paper's Table 2; the others the empirical Beaufort relation
    v = 0.836 B^1.5 m/s (which Table 2 follows to within 1 percent); level 0 is calm (0 m/s).
    """
    level = check_wind_level(level)
    if level in TABLE2:
        return TABLE2[level][0]
    return 0.836 * level ** 1.5


class WindModel:
    """The wind acting on the torso, stepped once per control step.

    After ``reset()`` / ``step()``: ``speed_mps``, ``force_n`` (magnitude) and
    ``force_vec_n`` (world frame, shape (3,)) describe the wind of the coming control step.
    """

    def __init__(self, config: WindConfig, level: int, rng: np.random.Generator):
        self.config = config
        self.level = check_wind_level(level)
        self.rng = rng
        self.mean_speed_mps = beaufort_mean_speed_mps(self.level)
        c = config
        self.gust = OrnsteinUhlenbeck(c.gust_theta_per_s, 0.0, c.gust_sigma, c.gust_dt_s, rng)
        self.direction = OrnsteinUhlenbeck(c.wind_direction_theta_per_s, c.wind_direction_rad,
                                           c.wind_direction_sigma_rad, c.gust_dt_s, rng)
        self.drag_n_per_speed2 = 0.5 * c.air_density_kgpm3 * c.frontal_area_m2 * c.drag_coefficient
        self.calibration_factor = self._calibration_factor()
        self.force_per_speed2 = c.wind_force_scale * self.calibration_factor * self.drag_n_per_speed2
        self.speed_mps = 0.0
        self.direction_rad = c.wind_direction_rad
        self.force_n = 0.0
        self.force_vec_n = np.zeros(3)

    def _calibration_factor(self) -> float:
        if not (self.config.calibrate_to_table2 and self.level in TABLE2):
            return 1.0
        mean_v2 = self.mean_speed_mps ** 2 + self.gust.stationary_std ** 2
        return TABLE2[self.level][1] / (self.drag_n_per_speed2 * mean_v2)

    @property
    def calm(self) -> bool:
        """Level 0: no wind at all (no gusts either)."""
        return self.level == 0

    def expected_force_n(self) -> float:
        """Expected drag force magnitude under the stationary gust law, N (ignores the
        clipping of negative speeds, negligible from level 3 up)."""
        if self.calm:
            return 0.0
        mean_v2 = self.mean_speed_mps ** 2 + self.gust.stationary_std ** 2
        return self.force_per_speed2 * mean_v2

    def reset(self) -> np.ndarray:
        """Start a new episode: gust drawn from its stationary law, direction at its mean."""
        self.gust.reset(stationary=True)
        self.direction.reset(x0=self.config.wind_direction_rad)
        self._update()
        return self.force_vec_n

    def step(self) -> np.ndarray:
        """Advance one control step and return the new force vector, N."""
        self.gust.step()
        if self.config.wind_direction_sigma_rad > 0:
            self.direction.step()
        self._update()
        return self.force_vec_n

    def _update(self) -> None:
        if self.calm:
            self.speed_mps, self.force_n = 0.0, 0.0
            self.force_vec_n = np.zeros(3)
            self.direction_rad = self.direction.x
            return
        self.speed_mps = max(0.0, self.mean_speed_mps + self.gust.x)
        self.direction_rad = self.direction.x
        self.force_n = self.force_per_speed2 * self.speed_mps ** 2
        self.force_vec_n = np.array([self.force_n * math.cos(self.direction_rad),
                                     self.force_n * math.sin(self.direction_rad), 0.0])


def calibration_table(episodes: int = 500, steps: int = 400, seed: int = 0,
                      config: WindConfig = WindConfig()) -> list[dict]:
    """Measured episode-average force per Beaufort level (``python -m gustwind.wind``)."""
    rng = np.random.default_rng(seed)
    rows = []
    for level in range(MAX_WIND_LEVEL + 1):
        averages = []
        for _ in range(episodes):
            wind = WindModel(config, level, rng)
            wind.reset()
            averages.append(sum(float(np.linalg.norm(wind.step())) for _ in range(steps)) / steps)
        model = WindModel(config, level, rng)
        rows.append({
            "level": level, "mean_speed_mps": model.mean_speed_mps,
            "calibration_factor": model.calibration_factor,
            "expected_force_n": model.expected_force_n(),
            "measured_force_n": float(np.mean(averages)),
            "episode_force_std_n": float(np.std(averages)),
            "table2_force_n": TABLE2.get(level, (None, None))[1],
        })
    return rows


if __name__ == "__main__":
    print("level  v_mean m/s  factor  expected N  measured N (episode avg, sd)  Table 2 N  error")
    for row in calibration_table():
        target = row["table2_force_n"]
        error = f"{100 * (row['measured_force_n'] / target - 1):+.1f}%" if target else ""
        print(f"{row['level']:5d}  {row['mean_speed_mps']:10.2f}  {row['calibration_factor']:6.3f}"
              f"  {row['expected_force_n']:10.4f}  {row['measured_force_n']:10.4f} "
              f"({row['episode_force_std_n']:.4f})        {target or '':>9}  {error}")
