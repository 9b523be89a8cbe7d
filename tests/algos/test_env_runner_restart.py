"""A remote env runner gets its config by value (algos.env_runner_group), so Ray can restart it:
no "constructor arguments in the object store" error from Ray's core worker, and a killed
runner comes back with the config it had.

Each case runs in a fresh Python process with its own local Ray, because Ray's core worker
writes the warning to that process's stderr (C++ logging, not Python's)."""
import subprocess
import sys

import pytest

pytestmark = pytest.mark.slow

#: Ray's core-worker line about restartable actors with constructor args in the object store.
RAY_WARNING = "has constructor arguments in the object store and max_restarts > 0"

SCRIPT = r'''
import os, signal, sys, time
import ray
ray.init(address="local", num_cpus=2, include_dashboard=False, log_to_driver=False)
from ray.tune.registry import register_env
from algos.registry import build_algorithm_config
from gustrun.rllib_config import ENV_NAME, make_env
import ray.rllib.algorithms.algorithm as algorithm
register_env(ENV_NAME, make_env)
config = build_algorithm_config("ddpg", {"actor_hiddens": [8], "critic_hiddens": [8]})
if sys.argv[1] == "rllib":  # RLlib's own group, for the control
    from ray.rllib.env.env_runner_group import EnvRunnerGroup
    algorithm.EnvRunnerGroup = EnvRunnerGroup
config.environment(ENV_NAME, env_config={"wind_level": 3})
config.env_runners(num_env_runners=1, num_cpus_per_env_runner=1, rollout_fragment_length=20)
config.fault_tolerance(restart_failed_env_runners=True)
algo = config.build_algo()
group = algo.env_runner_group
print("group", type(group).__name__)
if sys.argv[1] == "rllib":  # the warning comes at the runner's creation
    algo.stop()
    sys.exit(0)
pid = group.foreach_env_runner(lambda r: os.getpid(), local_env_runner=False)[0]
os.kill(pid, signal.SIGKILL)
deadline = time.time() + 120
while time.time() < deadline:
    try:
        got = group.foreach_env_runner(lambda r: (os.getpid(), r.config.env_config["wind_level"]),
                                       local_env_runner=False, timeout_seconds=10)
        if got and got[0][0] != pid:
            break
    except Exception:
        pass
    group.probe_unhealthy_env_runners()
    time.sleep(1)
print("restarted", got[0][0] != pid, "wind_level", got[0][1])
algo.stop()
'''


def _run(mode: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", SCRIPT, mode], capture_output=True, text=True,
                          timeout=400)


def test_env_runners_get_the_config_by_value_and_restart_without_ray_warning():
    out = _run("by-value")
    assert out.returncode == 0, out.stderr[-3000:]
    assert "group ConfigByValueEnvRunnerGroup" in out.stdout
    assert "restarted True wind_level 3" in out.stdout, out.stdout + out.stderr[-3000:]
    assert RAY_WARNING not in out.stderr + out.stdout


def test_rllibs_own_group_draws_the_warning():
    """The control: what the test above would see without algos.env_runner_group."""
    out = _run("rllib")
    assert out.returncode == 0, out.stderr[-3000:]
    assert "group EnvRunnerGroup" in out.stdout
    assert RAY_WARNING in out.stderr + out.stdout
