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

import dataclasses
from dataclasses import dataclass, field
from typing import Optional

from typing_extensions import Self

from ray.rllib.algorithms.algorithm import Algorithm
from ray.rllib.algorithms.algorithm_config import AlgorithmConfig, NotProvided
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
from algos.replay.her import HER_SETTINGS
from algos.settings import SettingChecker, set_provided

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


class A3CConfig(AlgorithmConfig):
    """Config of the A3C algorithm (asynchronous runners, central learner)."""

    def __init__(self, algo_class=None):
        super().__init__(algo_class=algo_class or A3C)
        # --- .training() ---
        self.actor_lr = 3e-4
        self.critic_lr = 1e-3
        self.lr = None  # unused: actor_lr / critic_lr apply (two optimizers)
        self.gamma = 0.99
        self.n_step = 20
        self.entropy_coeff = 1e-3
        self.vf_loss_coeff = 0.5
        self.standardize_advantages = False
        self.grad_clip = 1.0
        self.poll_timeout_s = 0.01
        # --- env runners: asynchronous A3C needs several; fragments cut episodes ---
        self.num_env_runners = 2
        self.batch_mode = "truncate_episodes"
        self.rollout_fragment_length = "auto"  # = n_step
        # --- reporting: iterations of at least 1 s of training ---
        self.min_time_s_per_iteration = 1
        self.min_sample_timesteps_per_iteration = 0

    def training(
        self,
        *,
        actor_lr: Optional[float] = NotProvided,
        critic_lr: Optional[float] = NotProvided,
        n_step: Optional[int] = NotProvided,
        entropy_coeff: Optional[float] = NotProvided,
        vf_loss_coeff: Optional[float] = NotProvided,
        standardize_advantages: Optional[bool] = NotProvided,
        poll_timeout_s: Optional[float] = NotProvided,
        **kwargs,
    ) -> Self:
        """Sets A3C's training settings.

        Args:
            actor_lr: Adam learning rate of the policy net (and its log-std).
            critic_lr: Adam learning rate of the value net.
            n_step: Rollout fragment length per sub-env = the n of the n-step returns
                (the 2016 A3C's t_max). Returns are bootstrapped from V(s_T) at its end.
            entropy_coeff: Weight of the entropy bonus (beta in Mnih et al. 2016).
            vf_loss_coeff: Weight of the value loss 0.5 (V - R)^2 in the total loss.
            standardize_advantages: Standardise advantages per batch (not in the 2016
                A3C; off by default).
            poll_timeout_s: How long one poll for ready runner fragments may wait, s.
        """
        super().training(**kwargs)
        set_provided(self, actor_lr=actor_lr, critic_lr=critic_lr, n_step=n_step,
                     entropy_coeff=entropy_coeff, vf_loss_coeff=vf_loss_coeff,
                     standardize_advantages=standardize_advantages,
                     poll_timeout_s=poll_timeout_s)
        return self

    def validate(self) -> None:
        super().validate()
        if self.in_evaluation:
            # The evaluation copy samples synchronously; A3C's loop is not used there.
            return
        if self.num_env_runners < 1:
            raise ValueError(
                f"num_env_runners={self.num_env_runners}: A3C samples asynchronously on "
                "remote env runners; set env_runners(num_env_runners=2) or more"
            )
        if int(self.n_step) < 1:
            raise ValueError(f"n_step={self.n_step}: must be >= 1")
        if self.rollout_fragment_length not in ("auto", self.n_step):
            raise ValueError(
                f"rollout_fragment_length={self.rollout_fragment_length}: A3C sets it "
                f"from n_step ({self.n_step}); leave it 'auto' and set n_step instead"
            )
        if self.batch_mode != "truncate_episodes":
            raise ValueError(
                f"batch_mode={self.batch_mode!r}: A3C learns from n-step fragments; "
                "use 'truncate_episodes'"
            )
        if self.entropy_coeff < 0:
            raise ValueError(f"entropy_coeff={self.entropy_coeff}: must be >= 0")
        if self.grad_clip is not None and self.grad_clip <= 0:
            raise ValueError(f"grad_clip={self.grad_clip}: must be > 0 or None (off)")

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
@dataclass
class A3CSettings:
    """Every A3C setting an experiment YAML may give (``algorithm.settings``)."""

    actor_hiddens: list = field(default_factory=lambda: [400, 300])
    """Hidden layer widths of the policy net (tanh); common name with DDPG."""
    critic_hiddens: list = field(default_factory=lambda: [400, 300])
    """Hidden layer widths of the state-value net (tanh); common name with DDPG."""
    actor_lr: float = 3e-4
    """Adam learning rate of the policy net (and its log-std)."""
    critic_lr: float = 1e-3
    """Adam learning rate of the value net."""
    gamma: float = 0.99
    """Discount factor per control step."""
    grad_clip: Optional[float] = 1.0
    """Clip each optimizer's gradient global norm to this (as DDPG); None = off."""
    n_step: int = 20
    """Fragment length per sub-env = n of the n-step returns (2016 A3C's t_max), steps."""
    entropy_coeff: float = 1e-3
    """Weight of the entropy bonus."""
    vf_loss_coeff: float = 0.5
    """Weight of the value loss in the total loss."""
    initial_action_std: float = 0.5
    """Starting std of the Gaussian policy, in normalised action units ([-1, 1])."""
    standardize_advantages: bool = False
    """Standardise advantages per batch (not in the 2016 A3C)."""

    def __post_init__(self):
        check = SettingChecker("A3C")
        check.hiddens("actor_hiddens", self.actor_hiddens)
        check.hiddens("critic_hiddens", self.critic_hiddens)
        check.positive("actor_lr", self.actor_lr)
        check.positive("critic_lr", self.critic_lr)
        check.in_range("gamma", self.gamma, 0.0, 1.0, low_open=True)
        check.grad_clip("grad_clip", self.grad_clip)
        check.positive_int("n_step", self.n_step)
        check.nonneg("entropy_coeff", self.entropy_coeff)
        check.nonneg("vf_loss_coeff", self.vf_loss_coeff)
        check.positive("initial_action_std", self.initial_action_std)
        check.boolean("standardize_advantages", self.standardize_advantages)
        check.done()


#: Off-policy settings (DDPG's and SAC's) that have no meaning for on-policy A3C: no replay,
#: no target nets, no HER.
_NOT_FOR_A3C = {
    "tau", "train_batch_size", "replay_buffer_capacity",
    "num_steps_sampled_before_learning_starts", "wind_force_info_key", *HER_SETTINGS,
}


def make_config(**settings) -> A3CConfig:
    """A3C configured from the experiment's ``algorithm.settings``.

    Unknown setting -> ValueError naming it. The runner adds env, env runners (keep at
    least 2 for asynchrony), seeds and callbacks.
    """
    known = {f.name for f in dataclasses.fields(A3CSettings)}
    not_applicable = sorted(set(settings) & _NOT_FOR_A3C)
    if not_applicable:
        raise ValueError(
            f"algorithm.settings: {not_applicable} do not apply to A3C (on-policy: no "
            "replay buffer, no target nets, no HER); remove them"
        )
    unknown = sorted(set(settings) - known)
    if unknown:
        raise ValueError(
            f"algorithm.settings: unknown A3C setting(s) {unknown}; known: {sorted(known)}"
        )
    s = A3CSettings(**settings)
    config = A3CConfig()
    config.training(
        actor_lr=s.actor_lr,
        critic_lr=s.critic_lr,
        gamma=s.gamma,
        grad_clip=s.grad_clip,
        n_step=int(s.n_step),
        entropy_coeff=s.entropy_coeff,
        vf_loss_coeff=s.vf_loss_coeff,
        standardize_advantages=s.standardize_advantages,
    )
    config.rl_module(
        model_config={
            MODEL_ACTOR_HIDDENS: [int(w) for w in s.actor_hiddens],
            MODEL_CRITIC_HIDDENS: [int(w) for w in s.critic_hiddens],
            MODEL_INITIAL_ACTION_STD: float(s.initial_action_std),
        }
    )
    return config
