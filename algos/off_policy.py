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

#: Most updates whose batches are sampled and converted to torch at once (memory bound:
#: 64 x 256 x 2 obs x 44 floats ~ 11 MB).
UPDATES_PER_CHUNK = 64


def sampled_lifetime(algorithm) -> int:
    """Env steps sampled over the algorithm's lifetime (restored from checkpoints)."""
    return algorithm.metrics.peek((ENV_RUNNER_RESULTS, NUM_ENV_STEPS_SAMPLED_LIFETIME), default=0)


def flat_replay_training_step(algorithm, buffer, *, updates_per_step: float,
                              batch_size: int) -> int:
    """One training step of an off-policy algorithm on ``buffer``; returns the updates run."""
    cfg = algorithm.config
    metrics = algorithm.metrics
    with metrics.log_time((TIMERS, ENV_RUNNER_SAMPLING_TIMER)):
        episodes, env_runner_results = synchronous_parallel_sample(
            worker_set=algorithm.env_runner_group,
            concat=True,
            sample_timeout_s=cfg.sample_timeout_s,
            _uses_new_env_runners=True,
            _return_metrics=True,
        )
    metrics.aggregate(env_runner_results, key=ENV_RUNNER_RESULTS)
    with metrics.log_time((TIMERS, REPLAY_BUFFER_ADD_DATA_TIMER)):
        num_new = buffer.add_episodes(episodes)

    lifetime = sampled_lifetime(algorithm)
    if lifetime < cfg.num_steps_sampled_before_learning_starts or len(buffer) == 0:
        return 0
    algorithm._update_credit += num_new * float(updates_per_step)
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

    with metrics.log_time((TIMERS, SYNCH_WORKER_WEIGHTS_TIMER)):
        algorithm.env_runner_group.sync_weights(
            from_worker_or_learner_group=algorithm.learner_group,
            policies=[DEFAULT_MODULE_ID],
            inference_only=True,
        )
    return total
