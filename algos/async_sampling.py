"""Asynchronous sampling on remote env runners: the one mechanism A3C and the off-policy loop
(``async_sampling``) share.

Each healthy remote runner always has one request in flight; a request carries the weights
current when it is sent (set weights, then sample: one remote call). The algorithm collects
whichever fragments are ready, sends those runners their next requests when it chooses (the
off-policy loop: at once, before it updates; A3C: after the update each fragment drives), and
tells the sampler how many learner updates it applied. A fragment's policy lag is the
number of updates applied between sending its weights and collecting it (0 = on-policy),
logged with :func:`log_policy_lag` under :data:`POLICY_LAG_MEAN` / :data:`POLICY_LAG_MAX`.
"""
from __future__ import annotations

import functools
from typing import List, Sequence, Tuple

import ray
from ray.rllib.core import COMPONENT_LEARNER, COMPONENT_RL_MODULE

#: Mean, over the fragments collected this iteration, of their policy lag (learner updates
#: applied between sending the runner its weights and learning from its fragment).
POLICY_LAG_MEAN = "policy_lag_updates_mean"
#: Largest policy lag of a fragment collected this iteration.
POLICY_LAG_MAX = "policy_lag_updates_max"


def set_weights_and_sample(env_runner, *, weights_ref, weights_version):
    """Runs on an env runner: take the given weights, sample one fragment, report."""
    if weights_ref is not None:
        env_runner.set_state({COMPONENT_RL_MODULE: weights_ref})
    episodes = env_runner.sample()
    return episodes, env_runner.get_metrics(), weights_version


#: One ready fragment: (runner id, episodes, the runner's metrics, policy lag in updates).
Fragment = Tuple[int, list, dict, int]


class AsyncSampler:
    """The in-flight sample requests of one algorithm (runner id -> the weights version sent).

    ``tag`` keeps its requests apart from other async calls on the same env runner group."""

    def __init__(self, tag: str):
        self.tag = tag
        #: Learner updates applied so far: the version of the weights sent next.
        self.version = 0
        #: Object-store copy of those weights, shared by every runner sent them (None: take
        #: them anew from the learner).
        self.weights_ref = None
        self.in_flight: dict[int, int] = {}

    def weights(self, algorithm):
        if self.weights_ref is None:
            state = algorithm.learner_group.get_state(
                components=COMPONENT_LEARNER + "/" + COMPONENT_RL_MODULE, inference_only=True,
            )[COMPONENT_LEARNER][COMPONENT_RL_MODULE]
            self.weights_ref = ray.put(state)
        return self.weights_ref

    def request(self, algorithm, runner_ids: Sequence[int]) -> None:
        """Send each runner a request carrying the current weights."""
        if not runner_ids:
            return
        fn = functools.partial(set_weights_and_sample, weights_ref=self.weights(algorithm),
                               weights_version=self.version)
        algorithm.env_runner_group.foreach_env_runner_async(
            fn, tag=self.tag, remote_worker_ids=list(runner_ids))
        for runner_id in runner_ids:
            self.in_flight[runner_id] = self.version

    def fill(self, algorithm) -> set:
        """Forget the requests of runners that died (a restarted one needs a new request) and
        send every healthy runner without one its request; returns the healthy runner ids."""
        healthy = set(algorithm.env_runner_group.healthy_env_runner_ids())
        for runner_id in list(self.in_flight):
            if runner_id not in healthy:
                del self.in_flight[runner_id]
        self.request(algorithm, sorted(healthy - set(self.in_flight)))
        return healthy

    def collect(self, algorithm, timeout_s: float) -> List[Fragment]:
        """The fragments ready within ``timeout_s`` (maybe none), with their policy lags."""
        ready = algorithm.env_runner_group.fetch_ready_async_reqs(
            tags=self.tag, timeout_seconds=timeout_s)
        out = []
        for runner_id, (episodes, metrics, version) in ready:
            self.in_flight.pop(runner_id, None)
            out.append((runner_id, episodes, metrics, self.version - version))
        return out

    def updated(self, num_updates: int) -> None:
        """The learner applied ``num_updates`` updates: later requests carry new weights."""
        self.version += num_updates
        self.weights_ref = None

    def sync_driver_runner(self, algorithm) -> None:
        """Keep the driver's own (non-sampling) env runner current, so that get_module(),
        checkpoints' env-runner state and evaluation see the newest policy."""
        if algorithm.env_runner is not None:
            algorithm.env_runner.set_state({COMPONENT_RL_MODULE: self.weights(algorithm)})


def log_policy_lag(metrics, group: str, lag: int) -> None:
    """Log one fragment's policy lag under ``(group, POLICY_LAG_MEAN / POLICY_LAG_MAX)``."""
    metrics.log_value((group, POLICY_LAG_MEAN), lag, reduce="mean")
    metrics.log_value((group, POLICY_LAG_MAX), lag, reduce="max")
