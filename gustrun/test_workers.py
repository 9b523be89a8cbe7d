"""Checkpoint tests on more than one process (``checkpoint.test_workers``).

A trial's checkpoint test runs seeded deterministic episodes one after another in the
trial's own process, the learner's: while it runs the learner waits, and with
``async_sampling`` so does the env runner, whose core then sits idle. With
``test_workers: N`` the trial starts N - 1 :class:`EpisodeWorker` actors beside it (0 CPUs
asked, so they run in the cores the trial already has, e.g. its env runner's) and each test
plays its episodes N at a time: episode i in the trial's process, i+1, ... on the workers
(:func:`gustwind.rollout.evaluate_policy`'s ``helpers``). Every process runs the same
TorchScript net of the deterministic policy (the one ``gustwind export`` writes), so an
episode's outcome does not depend on where it ran, and the summary counts the episodes in
seed order with the same early stop: the test decides what a one-process test decides.
"""
from __future__ import annotations

import io
import json
from typing import Callable

import numpy as np
import ray


def scripted_policy_bytes(module, obs_dim: int) -> bytes:
    """The deterministic policy of ``module`` (:func:`gustrun.evaluate.deterministic_policy`)
    traced to TorchScript, as bytes."""
    import torch

    from gustrun.evaluate import deterministic_policy

    was_training = module.training
    module.eval()
    try:
        with torch.no_grad():
            traced = torch.jit.trace(deterministic_policy(module),
                                     torch.zeros(1, obs_dim, dtype=torch.float32),
                                     check_trace=False)
        buffer = io.BytesIO()
        torch.jit.save(traced, buffer)
    finally:
        module.train(was_training)
    return buffer.getvalue()


def policy_of(script: bytes) -> Callable[[np.ndarray], np.ndarray]:
    """obs -> action of a policy traced by :func:`scripted_policy_bytes`."""
    import torch

    net = torch.jit.load(io.BytesIO(script))
    net.eval()

    def policy(obs: np.ndarray) -> np.ndarray:
        with torch.no_grad():
            action = net(torch.as_tensor(obs[None], dtype=torch.float32))
        return action[0].numpy().astype(np.float32)

    return policy


#: Envs an episode worker keeps open (the least recently used closes first): a test of
#: every level 0-6 in each of five directions is 35.
MAX_WORKER_ENVS = 48


@ray.remote(num_cpus=0)
class EpisodeWorker:
    """Runs judged episodes of the policy it was last given, one env per (env, wind level)."""

    def __init__(self):
        import torch

        torch.set_num_threads(1)
        self._envs: dict = {}
        self._policy = None

    def load(self, script: bytes) -> None:
        self._policy = policy_of(script)

    def episode(self, env_kwargs: dict, wind_level: int, seed: int):
        from gustwind.env import GustyBipedEnv
        from gustwind.rollout import judged_episode

        key = (json.dumps(env_kwargs, sort_keys=True, default=str), int(wind_level))
        if key in self._envs:
            self._envs[key] = self._envs.pop(key)  # the newest used last
        else:
            while len(self._envs) >= MAX_WORKER_ENVS:  # e.g. a force that keeps changing
                self._envs.pop(next(iter(self._envs))).close()
            self._envs[key] = GustyBipedEnv(wind_level=int(wind_level), **env_kwargs)
        return judged_episode(self._envs[key], self._policy, seed)

    def close(self) -> None:
        for env in self._envs.values():
            env.close()
        self._envs.clear()


class TestWorkers:
    """The trial's N - 1 episode workers and the helpers a test hands to evaluate_policy."""

    def __init__(self, count: int):
        self.workers = [EpisodeWorker.remote() for _ in range(count)]
        self.played = 0
        """Episodes the workers were given (a test's are counted as it runs them)."""

    def load(self, script: bytes) -> None:
        """Give every worker the policy to test (in order before its episodes: an actor runs
        its calls one at a time, as sent)."""
        ref = ray.put(script)
        for worker in self.workers:
            worker.load.remote(ref)

    def helpers(self, env_kwargs: dict, wind_level: int) -> list:
        def helper(worker):
            def start(seed: int):
                self.played += 1
                ref = worker.episode.remote(env_kwargs, int(wind_level), int(seed))
                return lambda: ray.get(ref)
            return start
        return [helper(w) for w in self.workers]

    def stop(self) -> None:
        for worker in self.workers:
            try:
                ray.kill(worker)
            except Exception:  # noqa: BLE001  (already gone with its node)
                pass
        self.workers = []
