"""Env throughput against the physics floor, measured side by side in one run (not a test).

    flock /tmp/gustwind-heavy.lock .venv/bin/python benchmarks/env_throughput.py [--steps 4000] \
        [--profiles geared mathworks] [--physics-hz 800 400]

For each scenario it times (1) ``env.step``; (2) inside those same env steps, the time spent
in PyBullet's ``stepSimulation`` alone ("in-env physics": the floor for exactly the states
the env visited); and (3) a bare loop of ``stepSimulation`` calls on the same URDF with the
same physics settings and substeps (the env's own PyBullet client, motors set once per
control step from the same kind of actions, untimed). It prints control steps per second
for each and the ratios env / in-env physics and env / bare loop. The goal (issue 2) is
env <= 1.25 x bare physics. The process is pinned to one core.

Scenarios: ``gait``: the scripted stepping gait at wind level 3 (the robot stays up);
``random``: Gaussian actions (sigma 0.3, like a learner's warm-up) at level 3, falling often;
resets are not timed in either loop.
"""
from __future__ import annotations

import argparse
import os
import platform
import time

import numpy as np
import pybullet as p

from gustwind.env import OBS_FIELDS, GustyBipedEnv
from gustwind.sanity import ScriptedGait
from gustwind.config import add_wind_level_option


def _policy(kind, env, rng):
    if kind == "gait":
        gait = ScriptedGait(env.nominal_joint_angles_rad, env.config.actuator.max_torque_nm)
        return gait, gait.reset
    return (lambda obs: np.clip(rng.normal(0.0, 0.3, 10), -1, 1).astype(np.float32)), (
        lambda: None)


class _TimedStep:
    """Wraps pybullet.stepSimulation to add up the time spent inside it."""

    def __init__(self):
        self.real, self.total = p.stepSimulation, 0.0

    def __call__(self, *args, **kwargs):
        t0 = time.perf_counter()
        result = self.real(*args, **kwargs)
        self.total += time.perf_counter() - t0
        return result


def time_env(kind: str, steps: int, level: int, seed: int, **overrides):
    """(env.step seconds, seconds inside stepSimulation during them, episodes)."""
    env = GustyBipedEnv(wind_level=level, **overrides)
    rng = np.random.default_rng(seed)
    policy, reset_policy = _policy(kind, env, rng)
    obs, _ = env.reset(seed=seed)
    reset_policy()
    elapsed, episodes = 0.0, 1
    timed = _TimedStep()
    p.stepSimulation = timed
    try:
        for _ in range(steps):
            action = policy(obs)
            t0 = time.perf_counter()
            obs, _, terminated, truncated, _ = env.step(action)
            elapsed += time.perf_counter() - t0
            if terminated or truncated:
                inside = timed.total
                obs, _ = env.reset()
                timed.total = inside  # resets are not timed
                reset_policy()
                episodes += 1
    finally:
        p.stepSimulation = timed.real
    env.close()
    return elapsed, timed.total, episodes


def _state_obs(env) -> np.ndarray:
    """The observation fields the policies read, straight from PyBullet (untimed)."""
    cid, robot = env.physics_client, env.robot_id
    obs = np.zeros(44, np.float32)
    states = p.getJointStates(robot, range(10), physicsClientId=cid)
    obs[OBS_FIELDS["joint_angles_rad"]] = [s[0] for s in states]
    obs[OBS_FIELDS["joint_velocities_rad_s"]] = [s[1] for s in states]
    obs[OBS_FIELDS["torso_velocity_mps"]] = p.getBaseVelocity(robot, physicsClientId=cid)[0]
    orn = p.getBasePositionAndOrientation(robot, physicsClientId=cid)[1]
    obs[OBS_FIELDS["torso_roll_pitch_yaw_rad"]] = p.getEulerFromQuaternion(orn)
    return obs


def time_bare(kind: str, steps: int, level: int, seed: int, **overrides) -> float:
    env = GustyBipedEnv(wind_level=level, **overrides)
    rng = np.random.default_rng(seed)
    policy, reset_policy = _policy(kind, env, rng)
    cid, robot, substeps = env.physics_client, env.robot_id, env.substeps
    actuators, joints = env._actuators, list(range(10))
    termination_limit = env.config.episode.max_joint_angle_rad
    env.reset(seed=seed)
    reset_policy()
    elapsed, step_in_episode = 0.0, 0
    for _ in range(steps):
        obs = _state_obs(env)
        targets, forces = actuators.motor_settings(policy(obs), obs[OBS_FIELDS[
            "joint_velocities_rad_s"]])
        p.setJointMotorControlArray(robot, joints, p.VELOCITY_CONTROL, targetVelocities=targets,
                                    forces=forces, physicsClientId=cid)
        t0 = time.perf_counter()
        for _ in range(substeps):
            p.stepSimulation(physicsClientId=cid)
        elapsed += time.perf_counter() - t0
        step_in_episode += 1
        z = p.getBasePositionAndOrientation(robot, physicsClientId=cid)[0][2]
        q = obs[OBS_FIELDS["joint_angles_rad"]]
        if z < 0.1 or np.abs(q).max() > termination_limit or step_in_episode >= 400:
            env.reset()
            reset_policy()
            step_in_episode = 0
    env.close()
    return elapsed


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=4000, help="control steps per loop")
    add_wind_level_option(parser)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--scenarios", nargs="+", default=["gait", "random"])
    parser.add_argument("--repeats", type=int, default=2, help="alternating env/bare rounds")
    parser.add_argument("--actuator-update-substeps", type=int, nargs="+", default=[1],
                        help="env setting actuator_update_substeps values to compare")
    parser.add_argument("--profiles", nargs="+", default=["geared", "mathworks"],
                        help="dynamics profiles to compare (gustwind.config.PROFILES)")
    parser.add_argument("--physics-hz", type=float, nargs="+", default=[800.0],
                        help="physics rates to compare, e.g. 800 400")
    args = parser.parse_args(argv)
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})
    probe = GustyBipedEnv(wind_level=args.wind_level)
    print(f"gustwind env throughput | {platform.processor() or platform.machine()} | one core | "
          f"physics {1 / probe.config.physics.physics_timestep_s:.0f} Hz, {probe.substeps} "
          f"substeps per {probe.control_period_s * 1000:.0f} ms control step, "
          f"{probe.config.physics.solver_iterations} solver iterations, wind level {args.wind_level}")
    probe.close()
    print(f"{'profile':9s}  {'Hz':>4s}  {'scenario':8s}  {'upd':>3s}  {'env steps/s':>11s}  {'in-env physics':>14s}  "
          f"{'bare loop':>9s}  {'bare substeps/s':>15s}  {'env/in-env':>10s}  "
          f"{'env/bare':>8s}  episodes")
    grid = [(profile, hz, kind, update) for profile in args.profiles for hz in args.physics_hz
            for kind in args.scenarios for update in args.actuator_update_substeps]
    for profile, hz, kind, update in grid:
        overrides = dict(profile=profile, physics_timestep_s=1.0 / hz,
                         actuator_update_substeps=update)
        substeps = int(round(probe.control_period_s * hz))
        env_time = inside_time = bare_time = 0.0
        episodes = 0
        for _ in range(args.repeats):  # alternate, so load drifts hit both alike
            t, inside, e = time_env(kind, args.steps, args.wind_level, args.seed, **overrides)
            env_time, inside_time, episodes = env_time + t, inside_time + inside, episodes + e
            bare_time += time_bare(kind, args.steps, args.wind_level, args.seed, **overrides)
        n = args.steps * args.repeats
        print(f"{profile:9s}  {hz:4.0f}  {kind:8s}  {update:3d}  {n / env_time:11.0f}  "
              f"{n / inside_time:14.0f}  {n / bare_time:9.0f}  {n * substeps / bare_time:15.0f}  "
              f"{env_time / inside_time:10.3f}  {env_time / bare_time:8.3f}  {episodes}",
              flush=True)


if __name__ == "__main__":
    main()
