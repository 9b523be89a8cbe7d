"""The off-policy training step DDPG and SAC share: sample, store, update, sync.

As SB3 keeps collection, replay and learning-starts once (``OffPolicyAlgorithm``) and each
algorithm implements only its update, :func:`flat_replay_training_step` is the loop around
the flat replay buffer (``algos.replay.HERTransitionReplayBuffer``) and each algorithm's
learner provides ``update_from_arrays(arrays, sampled_lifetime)``:

  1. sample ``rollout_fragment_length`` steps per sub-env from the env runners;
  2. append the episode chunks to the buffer (HER relabels falls);
  3. once ``num_steps_sampled_before_learning_starts`` env steps exist, owe
     ``updates_per_step`` x (new env steps) updates (fractions carry over in
     ``algorithm._update_credit``) and run them, batches drawn for up to
     :data:`UPDATES_PER_CHUNK` updates at once and handed to the learner in one call;
  4. push the new weights to the env runners.

With ``async_sampling`` (at least one remote env runner) steps 1 and 4 overlap the update:
each remote runner always has one fragment request in flight, and a request carries the
weights current when it is sent. A training step waits for a fragment, at once sends that
runner its next request (it samples while the learner updates here), then stores and
updates as above. The update-to-data ratio is the synchronous one (the same credit per new
env step); the policy that sampled a fragment is at most one training step's updates behind
the learner (the lag is logged under :data:`OFF_POLICY_RESULTS`).
"""
from __future__ import annotations

import ray
from ray.rllib.core import COMPONENT_LEARNER, COMPONENT_RL_MODULE, DEFAULT_MODULE_ID
from ray.rllib.execution.rollout_ops import synchronous_parallel_sample
from ray.rllib.utils.metrics import (
    ALL_MODULES,
    ENV_RUNNER_RESULTS,
    ENV_RUNNER_SAMPLING_TIMER,
    LEARNER_RESULTS,
    LEARNER_UPDATE_TIMER,
    NUM_ENV_STEPS_SAMPLED_LIFETIME,
    NUM_ENV_STEPS_TRAINED_LIFETIME,
    REPLAY_BUFFER_ADD_DATA_TIMER,
    REPLAY_BUFFER_SAMPLE_TIMER,
    SYNCH_WORKER_WEIGHTS_TIMER,
    TIMERS,
)

#: Most updates whose batches are sampled and converted to torch at once (memory bound:
#: 64 x 256 x 2 obs x 44 floats ~ 11 MB).
UPDATES_PER_CHUNK = 64


#: Result key of the off-policy loop's own metrics: updates per env step (lifetime, both
#: modes) and, with async sampling, the policy lag in updates (mean and max per iteration).
OFF_POLICY_RESULTS = "off_policy"
UPDATES_PER_ENV_STEP = "updates_per_env_step"
#: Env steps that earned updates (those of the fragments stored once learning started).
CREDITED_ENV_STEPS = "env_steps_credited_lifetime"
POLICY_LAG_MEAN = "policy_lag_updates_mean"
POLICY_LAG_MAX = "policy_lag_updates_max"
_SAMPLE_TAG = "off_policy_sample"
#: Seconds one wait for a ready fragment blocks before it looks again (runner health).
_POLL_S = 1.0


def set_weights_and_sample(env_runner, *, weights_ref, weights_version):
    """Runs on an env runner: take the given weights, sample one fragment, report (A3C's
    asynchronous runners use it too)."""
    if weights_ref is not None:
        env_runner.set_state({COMPONENT_RL_MODULE: weights_ref})
    episodes = env_runner.sample()
    return episodes, env_runner.get_metrics(), weights_version


class _AsyncSampling:
    """The in-flight requests of one algorithm (runner id -> the weights version sent)."""

    def __init__(self):
        self.version = 0          # learner updates applied; the version of the weights sent next
        self.weights_ref = None   # object-store copy of those weights (None: take them anew)
        self.in_flight: dict[int, int] = {}

    def weights(self, algorithm):
        if self.weights_ref is None:
            state = algorithm.learner_group.get_state(
                components=COMPONENT_LEARNER + "/" + COMPONENT_RL_MODULE, inference_only=True,
            )[COMPONENT_LEARNER][COMPONENT_RL_MODULE]
            self.weights_ref = ray.put(state)
        return self.weights_ref

    def request(self, algorithm, runner_ids) -> None:
        if not runner_ids:
            return
        sent = self.weights(algorithm)
        algorithm.env_runner_group.foreach_env_runner_async(
            lambda runner, w=sent, v=self.version: set_weights_and_sample(
                runner, weights_ref=w, weights_version=v),
            tag=_SAMPLE_TAG, remote_worker_ids=list(runner_ids))
        for runner_id in runner_ids:
            self.in_flight[runner_id] = self.version

    def sample(self, algorithm, timeout_s: float):
        """Wait for the next fragments; send their runners their next requests at once."""
        group = algorithm.env_runner_group
        healthy = set(group.healthy_env_runner_ids())
        if not healthy:
            raise RuntimeError("async_sampling: no healthy remote env runner is left")
        for runner_id in list(self.in_flight):
            if runner_id not in healthy:
                del self.in_flight[runner_id]
        self.request(algorithm, sorted(healthy - set(self.in_flight)))
        waited, ready = 0.0, []
        while not ready:
            ready = group.fetch_ready_async_reqs(tags=_SAMPLE_TAG, timeout_seconds=_POLL_S)
            waited += _POLL_S
            if not ready and timeout_s and waited >= timeout_s:
                raise TimeoutError(f"async_sampling: no fragment in {timeout_s:.0f} s "
                                   "(sample_timeout_s)")
        episodes, metrics, lags = [], [], []
        for runner_id, (eps, runner_metrics, version) in ready:
            self.in_flight.pop(runner_id, None)
            episodes.extend(eps)
            metrics.append(runner_metrics)
            lags.append(self.version - version)
        self.request(algorithm, sorted(runner_id for runner_id, _ in ready))
        return episodes, metrics, lags

    def updated(self, algorithm, num_updates: int) -> None:
        self.version += num_updates
        self.weights_ref = None
        # Keep the driver's own env runner current (get_module, evaluation, checkpoints).
        if algorithm.env_runner is not None:
            algorithm.env_runner.set_state({COMPONENT_RL_MODULE: self.weights(algorithm)})


def sampled_lifetime(algorithm) -> int:
    """Env steps sampled over the algorithm's lifetime (restored from checkpoints)."""
    return algorithm.metrics.peek((ENV_RUNNER_RESULTS, NUM_ENV_STEPS_SAMPLED_LIFETIME), default=0)


def check_async_sampling(num_env_runners: int) -> None:
    """The one-line error for ``async_sampling`` without a remote env runner."""
    if num_env_runners < 1:
        raise ValueError(
            f"async_sampling needs at least one remote env runner (num_env_runners="
            f"{num_env_runners}): set env_runners.num_env_runners: 1 (it samples on its own "
            "core while the learner updates), or async_sampling: false")


class FlatReplayCheckpoints:
    """Checkpoints that carry the flat replay buffer and the update credit, so that a
    resumed trial (``--resume``) goes on learning from the transitions it had, not from an
    empty buffer. Mixed in ahead of the RLlib algorithm class (DDPG, GustSAC); each names
    its two state keys (kept per algorithm: checkpoints written before the mixin existed
    use them) and says where its buffer is (:meth:`flat_replay_buffer`, None if it uses
    RLlib's own). The buffer is saved when ``config.store_buffer_in_checkpoints`` is on
    (read with getattr: a config pickled before the setting existed, in a resumed grid,
    saves it)."""

    BUFFER_STATE_KEY: str
    CREDIT_STATE_KEY: str

    def flat_replay_buffer(self):
        raise NotImplementedError

    def get_state(self, *args, **kwargs):
        state = super().get_state(*args, **kwargs)
        buffer = self.flat_replay_buffer()
        if buffer is not None and getattr(self.config, "store_buffer_in_checkpoints", True):
            state[self.BUFFER_STATE_KEY] = buffer.get_state()
        state[self.CREDIT_STATE_KEY] = self._update_credit
        return state

    def set_state(self, state) -> None:
        buffer_state = state.pop(self.BUFFER_STATE_KEY, None)
        self._update_credit = state.pop(self.CREDIT_STATE_KEY, 0.0)
        buffer = self.flat_replay_buffer()
        if buffer_state is not None and buffer is not None:
            buffer.set_state(buffer_state)
        super().set_state(state)


def flat_replay_training_step(algorithm, buffer, *, updates_per_step: float,
                              batch_size: int, async_sampling: bool = False) -> int:
    """One training step of an off-policy algorithm on ``buffer``; returns the updates run."""
    cfg = algorithm.config
    metrics = algorithm.metrics
    pipeline = None
    with metrics.log_time((TIMERS, ENV_RUNNER_SAMPLING_TIMER)):
        if async_sampling:
            pipeline = algorithm.__dict__.get("_async_sampling")
            if pipeline is None:
                pipeline = algorithm._async_sampling = _AsyncSampling()
            episodes, env_runner_results, lags = pipeline.sample(algorithm, cfg.sample_timeout_s)
            for lag in lags:
                metrics.log_value((OFF_POLICY_RESULTS, POLICY_LAG_MEAN), lag, reduce="mean")
                metrics.log_value((OFF_POLICY_RESULTS, POLICY_LAG_MAX), lag, reduce="max")
        else:
            episodes, env_runner_results = synchronous_parallel_sample(
                worker_set=algorithm.env_runner_group,
                concat=True,
                sample_timeout_s=cfg.sample_timeout_s,
                _uses_new_env_runners=True,
                _return_metrics=True,
            )
    metrics.aggregate(env_runner_results, key=ENV_RUNNER_RESULTS)
    total = _store_and_update(algorithm, buffer, episodes, updates_per_step=updates_per_step,
                              batch_size=batch_size, sync=pipeline is None)
    if pipeline is not None and total:
        pipeline.updated(algorithm, total)
    # Updates per env step owed updates (the update-to-data ratio that was run).
    updates = metrics.peek((LEARNER_RESULTS, ALL_MODULES, "num_updates_lifetime"), default=0)
    credited = metrics.peek((OFF_POLICY_RESULTS, CREDITED_ENV_STEPS), default=0)
    if updates and credited:
        metrics.log_value((OFF_POLICY_RESULTS, UPDATES_PER_ENV_STEP), updates / credited,
                          window=1)
    return total


def _store_and_update(algorithm, buffer, episodes, *, updates_per_step: float, batch_size: int,
                      sync: bool) -> int:
    cfg = algorithm.config
    metrics = algorithm.metrics
    with metrics.log_time((TIMERS, REPLAY_BUFFER_ADD_DATA_TIMER)):
        num_new = buffer.add_episodes(episodes)

    lifetime = sampled_lifetime(algorithm)
    if lifetime < cfg.num_steps_sampled_before_learning_starts or len(buffer) == 0:
        return 0
    algorithm._update_credit += num_new * float(updates_per_step)
    metrics.log_value((OFF_POLICY_RESULTS, CREDITED_ENV_STEPS), num_new, reduce="lifetime_sum")
    num_updates = int(algorithm._update_credit)
    algorithm._update_credit -= num_updates
    if num_updates == 0:
        return 0

    results = []
    for start in range(0, num_updates, UPDATES_PER_CHUNK):
        n = min(UPDATES_PER_CHUNK, num_updates - start)
        with metrics.log_time((TIMERS, REPLAY_BUFFER_SAMPLE_TIMER)):
            arrays = buffer.sample(batch_size, num_batches=n)
        with metrics.log_time((TIMERS, LEARNER_UPDATE_TIMER)):
            out = algorithm.learner_group.foreach_learner(
                lambda learner, a=arrays, t=lifetime: learner.update_from_arrays(a, t)
            )
            results.append(next(iter(out)).get())
    total = sum(r["num_updates"] for r in results)
    means = {k: sum(r[k] * r["num_updates"] for r in results) / total
             for k in results[0] if k not in ("num_updates", "num_actor_updates")}
    metrics.log_dict(means, key=(LEARNER_RESULTS, DEFAULT_MODULE_ID), window=1)
    metrics.log_value((LEARNER_RESULTS, ALL_MODULES, NUM_ENV_STEPS_TRAINED_LIFETIME),
                      total * batch_size, reduce="lifetime_sum")
    metrics.log_value((LEARNER_RESULTS, ALL_MODULES, "num_updates_lifetime"), total,
                      reduce="lifetime_sum")

    if not sync:  # async: the runners' next requests carry the new weights
        return total
    with metrics.log_time((TIMERS, SYNCH_WORKER_WEIGHTS_TIMER)):
        algorithm.env_runner_group.sync_weights(
            from_worker_or_learner_group=algorithm.learner_group,
            policies=[DEFAULT_MODULE_ID],
            inference_only=True,
        )
    return total
