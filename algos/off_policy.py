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
- a settings dataclass subclassing :class:`OffPolicySettings` (its own settings beside the
  shared ones), and an ``AlgorithmConfig`` subclass whose ``get_default_learner_class``
  returns the learner and that holds the settings as attributes
  (:meth:`OffPolicySettings.rllib_attributes`; ``algos.ddpg.DDPGConfig`` shows how);
- an ``Algorithm`` subclass with :class:`FlatReplayAlgorithm` first in its bases (the
  buffer, the warm-up and the training step), naming its seed stream and state keys;
- a ``make_config(**settings)`` in its package and a line in ``algos.registry``.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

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
from algos.exploration import set_uniform_actions
from algos.flat_replay_learner import COUNT_PREFIX, NUM_UPDATES
from algos.metrics import HER_RELABELED_TRANSITIONS
from algos.replay.her import HERSettings
from algos.replay.transition_buffer import HERTransitionReplayBuffer
from algos.settings import LearnerSettings, SettingChecker, check_info_keys, group, setting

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


def check_async_sampling(check: SettingChecker, num_env_runners: int) -> None:
    """The error of ``async_sampling`` without a remote env runner."""
    if num_env_runners < 1:
        check.error("async_sampling",
                    f"needs at least one remote env runner (num_env_runners={num_env_runners}): "
                    "set env_runners.num_env_runners: 1 (it samples on its own core while the "
                    "learner updates), or async_sampling: false")


@dataclass(frozen=True)
class OffPolicySettings(LearnerSettings):
    """The settings of every learner on the flat-replay loop (DDPG's, SAC's): the shared
    learner settings plus target updates, batch, replay buffer, learning starts, the update
    ratio, async sampling and the modified HER (nested; given flat: her, her_window, ...).
    Defaults are MathWorks' biped DDPG settings where the paper gives none."""

    tau: float = setting(5e-3, "in_range", 0.0, 1.0, True)
    """Soft target update rate, target <- tau online + (1 - tau) target."""
    train_batch_size: int = setting(256, "positive_int")
    """Transitions per gradient update."""
    replay_buffer_capacity: int = setting(1_000_000, "positive_int")
    """Transitions kept in the replay buffer."""
    num_steps_sampled_before_learning_starts: int = setting(1000, "nonneg_int")
    """Env steps sampled before the first update (counted over the trial's lifetime)."""
    updates_per_step: float = setting(1.0, "positive")
    """Gradient updates per sampled env step (the update-to-data ratio)."""
    rollout_fragment_length: int = setting(64, "positive_int")
    """Env steps per sub-env an env runner samples per call."""
    async_sampling: bool = setting(False, "boolean")
    """The remote env runners sample their next fragment while the learner updates on the
    last one (one trial on two cores; needs env_runners.num_env_runners >= 1). The update
    ratio stays updates_per_step; a fragment's policy is at most one training step's updates
    old (the lag is logged)."""
    lr_decay_env_steps: int = setting(0, "nonneg_int")
    """0: off. Else the actor's and the critics' learning rates fall linearly from actor_lr /
    critic_lr to lr_final_fraction of them over this many sampled env steps, then stay there
    (DDPG, CrossQ; SAC keeps RLlib's schedules and refuses it)."""
    lr_final_fraction: float = setting(0.1, "in_range", 0.0, 1.0)
    """Where lr_decay_env_steps ends, as a fraction of the set learning rates."""
    mirror_augmentation: bool = setting(False, "boolean")
    """Train on each sampled transition or, half the time, its mirror image (symmetric data
    augmentation): obs, action and next obs reflected by the config's ``mirror_maps``, the
    env's left-right symmetry (gustwind experiments set it from gustwind.symmetry), the
    reward kept. A crosswind from one side then teaches the other; the update's cost is
    the same."""
    store_buffer_in_checkpoints: bool = setting(True, "boolean")
    """Save the filled part of the replay buffer with each checkpoint, so that a --resume
    continues with the experience it had (100k transitions of the 44-dim obs: about 40 MB)."""
    her_settings: HERSettings = group(HERSettings)
    """The modified HER (paper 2.3, Algorithm 1): algos.replay.her.HERSettings."""

    #: Setting name -> the RLlib config attribute that holds it, where the two differ.
    RLLIB_NAMES: ClassVar[dict] = {"train_batch_size": "train_batch_size_per_learner"}

    def check(self, check: SettingChecker) -> None:
        super().check(check)
        capacity, batch = self.replay_buffer_capacity, self.train_batch_size
        if isinstance(capacity, int) and isinstance(batch, int) and 0 < capacity < batch:
            check.fail("replay_buffer_capacity", capacity,
                       f"an integer >= train_batch_size ({batch})")

    def rllib_attributes(self) -> dict:
        """Every setting under the name of the RLlib config attribute that holds it."""
        return {self.RLLIB_NAMES.get(k, k): v for k, v in self.flat().items()}

    @classmethod
    def from_config(cls, config, check: SettingChecker):
        """The settings an RLlib config holds as :meth:`rllib_attributes`, their errors added
        to ``check`` (what a config's validate() reads back, so that a setting changed
        through RLlib's API is checked as one from a file)."""
        return cls.from_settings({name: getattr(config, cls.RLLIB_NAMES.get(name, name))
                                  for name in cls.names()}, check)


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


class FlatReplayAlgorithm(FlatReplayCheckpoints):
    """The whole off-policy loop around a flat HER replay buffer, for an ``Algorithm``
    whose learner is a ``FlatReplayLearner`` (DDPG, CrossQ): ``setup`` checks the info keys
    HER and adaptive exploration read and makes the seeded buffer; ``training_step`` runs
    the random warm-up switch and :func:`flat_replay_training_step`. A subclass names
    :attr:`ALGORITHM_NAME` (its messages), :attr:`BUFFER_SEED_STREAM` (the buffer's seed
    stream, kept per algorithm so that a seed reproduces its earlier runs) and the two
    checkpoint state keys."""

    ALGORITHM_NAME: ClassVar[str]
    BUFFER_SEED_STREAM: ClassVar[int]

    def setup(self, config) -> None:
        super().setup(config)
        cfg = self.config
        needed = {}
        if cfg.her:
            needed["fall_info_key"] = cfg.fall_info_key
        if cfg.adaptive_exploration:
            needed["wind_force_info_key"] = cfg.wind_force_info_key
        check_info_keys(self, needed, self.ALGORITHM_NAME)
        seed = cfg.seed
        self.replay_buffer = HERTransitionReplayBuffer(
            cfg.replay_buffer_capacity,
            rng=np.random.default_rng(None if seed is None else np.random.SeedSequence(
                entropy=int(seed), spawn_key=(self.BUFFER_SEED_STREAM,))),
            her=HERSettings.of(cfg),
        )
        # Fractional updates owed (updates_per_step x new steps need not be whole).
        self._update_credit = 0.0
        # Whether the env runners were told to act at random (random_warmup).
        self._random_actions_on = False

    def _set_random_warmup(self, sampled: int) -> None:
        """Tell the env runners' noise connectors whether to act at random (warm-up)."""
        cfg = self.config
        on = bool(cfg.random_warmup) and sampled < cfg.num_steps_sampled_before_learning_starts
        if on != self._random_actions_on:
            self.env_runner_group.foreach_env_runner(
                lambda runner, on=on: set_uniform_actions(runner, on), local_env_runner=True)
            self._random_actions_on = on

    def training_step(self) -> None:
        cfg = self.config
        if cfg.random_warmup:
            self._set_random_warmup(sampled_lifetime(self))
        flat_replay_training_step(self, self.replay_buffer,
                                  updates_per_step=float(cfg.updates_per_step),
                                  batch_size=int(cfg.train_batch_size_per_learner),
                                  async_sampling=bool(cfg.async_sampling))
        self.metrics.log_value(HER_RELABELED_TRANSITIONS, self.replay_buffer.num_relabeled,
                               window=1)

    def flat_replay_buffer(self):
        return self.replay_buffer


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
