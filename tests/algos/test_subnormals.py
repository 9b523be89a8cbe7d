"""Subnormal floats are flushed in the threads that train and sample (algos.subnormals)."""
import subprocess
import sys

import pytest

from algos.subnormals import flushes_subnormals


def test_flushing_turns_on_in_a_process_that_starts_without_it():
    # Each check below means something only because a process starts without the mode.
    code = ("from algos.subnormals import flush_subnormals as s, flushes_subnormals as f; "
            "b = f(); ok = s(); print(b, ok, f())")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.split()
    if out[1] == "False":
        pytest.skip("this CPU has no flush-to-zero mode")
    assert out == ["False", "True", "True"]


@pytest.mark.slow
@pytest.mark.parametrize("name", ["ddpg", "sac", "a3c"])
def test_remote_learner_and_env_runner_flush_subnormals(ray_local, name):
    # A remote learner and a remote env runner, each in its own process that starts with
    # the CPU's default mode: only the learner's build() and the trials' env creator set it.
    from ray.tune.registry import register_env

    from algos.registry import build_algorithm_config
    from gustrun.rllib_config import ENV_NAME, make_env

    register_env(ENV_NAME, make_env)
    config = build_algorithm_config(name, {"actor_hiddens": [8], "critic_hiddens": [8]})
    config.environment(ENV_NAME, env_config={"wind_level": 3})
    config.env_runners(num_env_runners=1, num_cpus_per_env_runner=1)
    config.learners(num_learners=1, num_cpus_per_learner=1)
    algo = config.build_algo()
    try:
        assert algo.learner_group.foreach_learner(lambda learner: flushes_subnormals()) \
            .result_or_errors[0].get() is True
        assert algo.env_runner_group.foreach_env_runner(
            lambda runner: flushes_subnormals(), local_env_runner=False) == [True]
    finally:
        algo.stop()
