"""A3C on RLlib's new API stack: the paper's second baseline (section 3.4, Figure 11).

RLlib 2.60 has no A3C, and APPO/IMPALA are not A3C (they correct off-policy data with
V-trace). This one is asynchronous advantage actor-critic with a central learner:

- Several env runners sample rollout fragments of ``n_step`` steps (per sub-env) on their
  own, without waiting for each other: each has one request in flight at a time
  (``foreach_env_runner_async``), and the algorithm picks up whichever fragments are
  ready (``fetch_ready_async_reqs``).
- Each arriving batch is handed at once to the Learner, which computes the gradient of
  the n-step advantage actor-critic loss (``a3c_learner.py``; returns bootstrapped from
  V(s_T) at fragment ends, ``n_step_returns.py``) on the current parameters and applies it
  (one optimizer step per batch; no batching across runners, no importance weights).
- The weights after that update go back to the runner that delivered the batch, inside
  its next sample request (set weights, then sample: one remote call). The other runners
  keep sampling with whatever weights they last received. There is no global barrier.

Where gradients are computed, and how this differs from the 2016 A3C (Mnih et al.):
in the 2016 A3C every worker thread holds a copy of the parameters, computes the
gradient of its own n-step loss locally and applies it to the shared parameters
(Hogwild-style), then copies the shared parameters back. Here the env runners only act;
the gradient is computed in the Learner, on the learner's (newest) parameters, from a
fragment that the runner sampled with possibly older ones. Both are on-policy only up to
that lag and correct for it in no way; here the lag is explicit and measured.

How stale a batch may be: a runner's fragment was sampled with the weights it got with its
request. Between sending those weights and the fragment's update, the learner applies one
update per batch of every other runner that arrives in between. With R runners of equal
speed that is about R - 1 updates (and never more than the number of batches delivered
meanwhile). Logged every iteration as ``result["a3c"][POLICY_LAG_MEAN]`` /
``[POLICY_LAG_MAX]`` (in learner updates; 0 = exactly on-policy). The requests, weights
versions and lags are ``algos.async_sampling``'s (the off-policy loop's async mode uses it
too).
"""
from __future__ import annotations

import inspect
from dataclasses import dataclass

from typing_extensions import Self

from ray.rllib.algorithms.algorithm import Algorithm
from ray.rllib.algorithms.algorithm_config import AlgorithmConfig
from ray.rllib.core.rl_module.rl_module import RLModuleSpec
from ray.rllib.utils.metrics import (
    ALL_MODULES,
    ENV_RUNNER_RESULTS,
    LEARNER_RESULTS,
    LEARNER_UPDATE_TIMER,
    NUM_ENV_STEPS_SAMPLED_LIFETIME,
    NUM_MODULE_STEPS_TRAINED_LIFETIME,
    TIMERS,
)

from algos.async_sampling import (  # noqa: F401  (POLICY_LAG_*: A3C's result keys too)
    POLICY_LAG_MAX, POLICY_LAG_MEAN, AsyncSampler, log_policy_lag)
from algos.a3c.a3c_rl_module import (
    MODEL_ACTOR_HIDDENS,
    MODEL_CRITIC_HIDDENS,
    MODEL_INITIAL_ACTION_STD,
    A3CTorchRLModule,
)
from algos.replay.her import HERSettings
from algos.settings import LearnerSettings, SettingChecker, set_attributes, setting

# --- metric names (result["a3c"][...]) -------------------------------------------------------
#: Group key of A3C's own metrics in the training result.
A3C_RESULTS = "a3c"
# POLICY_LAG_MEAN / POLICY_LAG_MAX (algos.async_sampling): the batches' policy lags.
#: Learner updates (= batches learned from) this iteration.
NUM_UPDATES = "num_learner_updates"
#: Sub-dict: runner id (str) -> batches learned from that runner this iteration.
BATCHES_BY_RUNNER = "num_batches_by_runner"
#: Weights version (learner updates so far), lifetime.
WEIGHTS_VERSION = "weights_version"

#: Tag of A3C's in-flight sample requests.
_SAMPLE_TAG = "a3c_set_weights_and_sample"


@dataclass(frozen=True)
class A3CSettings(LearnerSettings):
    """Every A3C setting an experiment YAML may give (``algorithm.settings``): the shared
    learner ones (algos.settings.LearnerSettings; tanh nets here) and A3C's own."""

    ALGORITHM = "A3C"
    NOT_APPLICABLE = {name: "on-policy: no replay buffer, no target nets, no HER"
                      for name in ("tau", "train_batch_size", "replay_buffer_capacity",
                                   "num_steps_sampled_before_learning_starts",
                                   "wind_force_info_key", *HERSettings.names())}

    actor_lr: float = setting(3e-4, "positive")
    """Adam learning rate of the policy net (and its log-std)."""
    n_step: int = setting(20, "positive_int")
    """Fragment length per sub-env = n of the n-step returns (2016 A3C's t_max), steps;
    returns are bootstrapped from V(s_T) at its end."""
    entropy_coeff: float = setting(1e-3, "nonneg")
    """Weight of the entropy bonus (beta in Mnih et al. 2016)."""
    vf_loss_coeff: float = setting(0.5, "nonneg")
    """Weight of the value loss 0.5 (V - R)^2 in the total loss."""
    initial_action_std: float = setting(0.5, "positive")
    """Starting std of the Gaussian policy, in normalised action units ([-1, 1])."""
    standardize_advantages: bool = setting(False, "boolean")
    """Standardise advantages per batch (not in the 2016 A3C)."""

    def apply(self, config: "A3CConfig") -> "A3CConfig":
        """The one path onto the RLlib config: the nets into its model_config, every other
        setting an attribute."""
        attrs = self.flat()
        config.rl_module(model_config={
            MODEL_ACTOR_HIDDENS: [int(w) for w in attrs.pop("actor_hiddens")],
            MODEL_CRITIC_HIDDENS: [int(w) for w in attrs.pop("critic_hiddens")],
            MODEL_INITIAL_ACTION_STD: float(attrs.pop("initial_action_std")),
        })
        set_attributes(config, attrs)
        return config


#: A3C's settings that go into the RLlib module's model_config, not config attributes.
_MODEL_SETTINGS = ("actor_hiddens", "critic_hiddens", "initial_action_std")
#: A3C's settings held as config attributes.
_ATTRIBUTE_SETTINGS = tuple(n for n in A3CSettings.names() if n not in _MODEL_SETTINGS)
#: A3C's config attributes that RLlib's AlgorithmConfig.training() does not know.
_OWN_ATTRIBUTES = (frozenset(_ATTRIBUTE_SETTINGS) | {"poll_timeout_s"}) - frozenset(
    inspect.signature(AlgorithmConfig.training).parameters)


class A3CConfig(AlgorithmConfig):
    """Config of the A3C algorithm (asynchronous runners, central learner): the
    :class:`A3CSettings` (defaults, docs and bounds there) as attributes, and
    ``poll_timeout_s``, how long one poll for ready runner fragments may wait, s."""

    def __init__(self, algo_class=None):
        super().__init__(algo_class=algo_class or A3C)
        A3CSettings().apply(self)
        self.lr = None  # unused: actor_lr / critic_lr apply (two optimizers)
        self.poll_timeout_s = 0.01
        # --- env runners: asynchronous A3C needs several; fragments cut episodes ---
        self.num_env_runners = 2
        self.batch_mode = "truncate_episodes"
        self.rollout_fragment_length = "auto"  # = n_step
        # --- reporting: iterations of at least 1 s of training ---
        self.min_time_s_per_iteration = 1
        self.min_sample_timesteps_per_iteration = 0

    def training(self, **kwargs) -> Self:
        """A3C's settings (:class:`A3CSettings`), ``poll_timeout_s`` and
        AlgorithmConfig.training's own (gamma, grad_clip, ...)."""
        own = {k: kwargs.pop(k) for k in list(kwargs) if k in _OWN_ATTRIBUTES}
        super().training(**kwargs)
        set_attributes(self, own)
        return self

    def validate(self) -> None:
        super().validate()
        if self.in_evaluation:
            # The evaluation copy samples synchronously; A3C's loop is not used there.
            return
        check = SettingChecker("A3C")
        A3CSettings.from_settings({name: getattr(self, name) for name in _ATTRIBUTE_SETTINGS},
                                  check)
        if self.num_env_runners < 1:
            check.error("num_env_runners", f"{self.num_env_runners}: A3C samples "
                        "asynchronously on remote env runners; set env_runners.num_env_runners: "
                        "2 or more")
        if self.rollout_fragment_length not in ("auto", self.n_step):
            check.error("rollout_fragment_length", f"{self.rollout_fragment_length}: A3C sets "
                        f"it from n_step ({self.n_step}); leave it 'auto' and set n_step instead")
        if self.batch_mode != "truncate_episodes":
            check.error("batch_mode", f"{self.batch_mode!r}: A3C learns from n-step fragments; "
                        "use 'truncate_episodes'")
        check.done()

    def get_rollout_fragment_length(self, worker_index: int = 0) -> int:
        if self.rollout_fragment_length == "auto":
            return int(self.n_step)
        return int(self.rollout_fragment_length)

    def get_default_rl_module_spec(self) -> RLModuleSpec:
        return RLModuleSpec(module_class=A3CTorchRLModule)

    def get_default_learner_class(self):
        from algos.a3c.a3c_learner import A3CTorchLearner

        return A3CTorchLearner


class A3C(Algorithm):
    """Asynchronous advantage actor-critic: async runners, one central learner."""

    @classmethod
    def get_default_config(cls) -> A3CConfig:
        return A3CConfig()

    def setup(self, config) -> None:
        super().setup(config)
        # The in-flight requests and the weights version (learner updates applied so far).
        self._sampler = AsyncSampler(_SAMPLE_TAG)

    def training_step(self) -> None:
        sampler = self._sampler
        sampler.fill(self)
        ready = sampler.collect(self, self.config.poll_timeout_s)
        for runner_id, episodes, env_runner_metrics, lag in ready:
            self.metrics.aggregate([env_runner_metrics], key=ENV_RUNNER_RESULTS)
            log_policy_lag(self.metrics, A3C_RESULTS, lag)
            self.metrics.log_value((A3C_RESULTS, NUM_UPDATES), 1, reduce="sum")
            self.metrics.log_value(
                (A3C_RESULTS, BATCHES_BY_RUNNER, str(runner_id)), 1, reduce="sum"
            )

            with self.metrics.log_time((TIMERS, LEARNER_UPDATE_TIMER)):
                learner_results = self.learner_group.update(
                    episodes=episodes,
                    timesteps={
                        NUM_ENV_STEPS_SAMPLED_LIFETIME: self.metrics.peek(
                            (ENV_RUNNER_RESULTS, NUM_ENV_STEPS_SAMPLED_LIFETIME),
                            default=0,
                        ),
                        NUM_MODULE_STEPS_TRAINED_LIFETIME: self.metrics.peek(
                            (LEARNER_RESULTS, ALL_MODULES, NUM_MODULE_STEPS_TRAINED_LIFETIME),
                            default=0,
                        ),
                    },
                    num_epochs=1,
                    minibatch_size=None,
                )
            self.metrics.aggregate(learner_results, key=LEARNER_RESULTS)
            sampler.updated(1)
            # The new weights go back to the runner that delivered this batch, with its
            # next request; the other runners are not touched (no barrier).
            sampler.request(self, [runner_id])
        self.metrics.log_value((A3C_RESULTS, WEIGHTS_VERSION), sampler.version, reduce="max")
        if ready:
            sampler.sync_driver_runner(self)


# --- the registry's entry point ---------------------------------------------------------------
def make_config(**settings) -> A3CConfig:
    """A3C configured from the experiment's ``algorithm.settings``; bad, unknown or
    off-policy-only ones raise one SettingsError (a ValueError) listing them all. The runner
    adds env, env runners (keep at least 2 for asynchrony), seeds and callbacks."""
    return A3CSettings.from_settings(settings).apply(A3CConfig())
