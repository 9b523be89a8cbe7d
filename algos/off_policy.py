"""The off-policy training step DDPG and SAC share: sample, store, update, sync.

As SB3 keeps collection, replay and learning-starts once (``OffPolicyAlgorithm``) and each
algorithm implements only its update, :func:`flat_replay_training_step` is the loop around
the flat replay buffer (``algos.replay.HERTransitionReplayBuffer``) and each algorithm's
learner provides ``update_from_arrays(arrays, sampled_lifetime)``
(``algos.flat_replay_learner.FlatReplayLearner``, whose subclasses implement only the update):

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
the learner (the lag is logged under :data:`OFF_POLICY_RESULTS`; the sampler is
``algos.async_sampling``'s, A3C's too).

A new off-policy algorithm plugs in with four pieces (DDPG, ``algos/ddpg/``, is the model):

- a learner subclassing ``FlatReplayLearner`` (its update, its optimizers);
- an ``AlgorithmConfig`` subclass whose ``get_default_learner_class`` returns it, holding
  ``updates_per_step``, ``async_sampling``, ``store_buffer_in_checkpoints`` and the replay
  settings (``algos.ddpg.DDPGConfig`` shows them);
- an ``Algorithm`` subclass with :class:`FlatReplayCheckpoints` first in its bases, a
  ``HERTransitionReplayBuffer`` made in ``setup`` (and ``self._update_credit = 0.0``), and a
  ``training_step`` that calls :func:`flat_replay_training_step`;
- a ``make_config(**settings)`` in its package and a line in ``algos.registry``.
"""
from __future__ import annotations

from ray.rllib.core import DEFAULT_MODULE_ID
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

from algos.async_sampling import AsyncSampler, log_policy_lag
from algos.flat_replay_learner import COUNT_PREFIX, NUM_UPDATES

#: Most updates whose batches are sampled and converted to torch at once (memory bound:
#: 64 x 256 x 2 obs x 44 floats ~ 11 MB).
UPDATES_PER_CHUNK = 64


#: Result key of the off-policy loop's own metrics: updates per env step (lifetime, both
#: modes) and, with async sampling, the policy lag in updates (mean and max per iteration).
OFF_POLICY_RESULTS = "off_policy"
UPDATES_PER_ENV_STEP = "updates_per_env_step"
#: Env steps that earned updates (those of the fragments stored once learning started).
CREDITED_ENV_STEPS = "env_steps_credited_lifetime"
_SAMPLE_TAG = "off_policy_sample"
#: Seconds one wait for a ready fragment blocks before it looks again (runner health).
_POLL_S = 1.0


def _sample_async(algorithm, timeout_s: float):
    """Wait for the next fragments (algos.async_sampling); send their runners their next
    requests at once, so that they sample while the learner updates here."""
    sampler = algorithm.__dict__.get("_async_sampling")
    if sampler is None:
        sampler = algorithm._async_sampling = AsyncSampler(_SAMPLE_TAG)
    waited, ready = 0.0, []
    while not ready:
        if not sampler.fill(algorithm):
            raise RuntimeError("async_sampling: no healthy remote env runner is left")
        ready = sampler.collect(algorithm, _POLL_S)
        waited += _POLL_S
        if not ready and timeout_s and waited >= timeout_s:
            raise TimeoutError(f"async_sampling: no fragment in {timeout_s:.0f} s "
                               "(sample_timeout_s)")
    sampler.request(algorithm, sorted(runner_id for runner_id, *_ in ready))
    return sampler, ready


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
            pipeline, ready = _sample_async(algorithm, cfg.sample_timeout_s)
            episodes = [episode for _, eps, _, _ in ready for episode in eps]
            env_runner_results = [runner_metrics for _, _, runner_metrics, _ in ready]
            for *_, lag in ready:
                log_policy_lag(metrics, OFF_POLICY_RESULTS, lag)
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
        pipeline.updated(total)
        pipeline.sync_driver_runner(algorithm)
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
    total = sum(r[NUM_UPDATES] for r in results)
    means = {k: sum(r[k] * r[NUM_UPDATES] for r in results) / total
             for k in results[0] if not k.startswith(COUNT_PREFIX)}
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
