"""Probe: can the biped stand in strong wind from one side? A PD hold (3 N m/rad) of the start
crouch with the ankles' and hips' pitch (head/tail wind) or roll (crosswind) offset to lean it
into the wind, the offsets searched over a grid of +-24 deg in 4-degree steps, 2 seeded
episodes each; prints the longest stand (the shorter of its two episodes), in control steps.
  nice -n 19 .venv/bin/python scripts/probe_wind_stand.py 6 head
(docs/results/every_wind.md, "Probes of the strong winds")."""
import sys, itertools, time
import numpy as np
import gustwind
from gustwind.wind import WIND_DIRECTIONS
from gustwind.rollout import run_episode

level = int(sys.argv[1]); direction = sys.argv[2]
env = gustwind.GustyBipedEnv(wind_level=level, reward="reshaped", **WIND_DIRECTIONS[direction])
nominal, tmax = env.nominal_joint_angles_rad.copy(), env.config.actuator.max_torque_nm
best = None
grid = np.deg2rad(np.arange(-24, 25, 4))
pitch = direction in ("head", "tail")
t0 = time.time()
for a, h in itertools.product(grid, grid):
    target = nominal.copy()
    if pitch:
        target[[3, 8]] += a; target[[1, 6]] += h
    else:
        target[[4, 9]] += a; target[[0, 5]] += h
    def stand(o, target=target):
        return np.clip(3.0 * (target - o[11:21]) / tmax, -1, 1).astype(np.float32)
    steps = [run_episode(env, stand, seed=40000 + i).steps for i in range(2)]
    if best is None or min(steps) > best[0]:
        best = (min(steps), np.rad2deg(a), np.rad2deg(h))
print(f"level {level} {direction}: longest stand (min of 2 episodes) {best[0]} steps, "
      f"ankle {best[1]:+.0f} deg, hip {best[2]:+.0f} deg ({'pitch' if pitch else 'roll'}); "
      f"{time.time() - t0:.0f} s", flush=True)
