"""CrossQ's and DroQ's settings: their one home (default, one-line doc, bounds).

``crossq`` in an experiment file is :class:`CrossQSettings` as declared (Bhatt et al., ICLR
2024: batch renormalisation in the critics, no target networks, Adam beta1 0.5, policy delay
3, one update per env step); ``droq`` is the same algorithm with :data:`DROQ_PRESET` under
the file's settings (Hiraoka et al. 2022, as "A Walk in the Park" ran it: dropout and
LayerNorm in the critics, target networks, 20 updates per env step). A file's settings
override either; the bounds below hold for both.

Shared names mean what they mean for DDPG and SAC (``actor_hiddens``, ``critic_lr``,
``updates_per_step``, ``rollout_fragment_length``, the HER and exploration settings), so a
file can switch algorithms by its ``name``.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, fields
from typing import Optional, Union

from algos.ddpg.ddpg import DDPGConfig
from algos.ddpg.exploration import EXPLORATION_NOISES
from algos.replay.her import HERSettings, check_her
from algos.settings import SettingChecker

#: DDPG's exploration defaults (their home: DDPGConfig.__init__), shared where CrossQ adds
#: the same noise (the OU time constant and step, the wind-adaptive law, the info key).
_DDPG = DDPGConfig()


def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _fraction(check: SettingChecker, name: str, v) -> None:
    """A rate in [0, 1): dropout, Adam's betas."""
    if not (_is_number(v) and 0.0 <= v < 1.0):
        check.fail(name, v, "a number in [0, 1)")


@dataclass
class CrossQSettings:
    """Every CrossQ / DroQ setting an experiment YAML may give (``algorithm.settings``)."""

    # --- networks ------------------------------------------------------------------------
    actor_hiddens: list = field(default_factory=lambda: [256, 256])
    """Hidden widths of the policy net (ReLU), a squashed Gaussian as SAC's (CrossQ: 256-256)."""
    critic_hiddens: list = field(default_factory=lambda: [256, 256])
    """Hidden widths of each Q net (ReLU); the paper's are 2048-2048, sb3-contrib's 1024-1024."""
    twin_q: bool = True
    """Two Q nets, their minimum in the targets and in the actor's loss (clipped double Q)."""
    batch_renorm: bool = True
    """Batch renormalisation before each dense layer of the critics (CrossQ's core change)."""
    actor_batch_renorm: bool = True
    """Batch renormalisation before each dense layer of the policy net too (CrossQ's code)."""
    batch_renorm_momentum: float = 0.01
    """Weight of each training batch in batch renorm's running statistics (sbx: decay 0.99)."""
    batch_renorm_warmup_steps: int = 100_000
    """Training passes per batch-renorm layer done as plain batch norm before r, d apply."""
    batch_renorm_eps: float = 1e-3
    """Added to every variance batch renorm takes a square root of (CrossQ's code: 0.001)."""
    critic_dropout: float = 0.0
    """Dropout rate after each hidden dense layer of the critics, training mode only (DroQ: 0.01)."""
    critic_layer_norm: bool = False
    """LayerNorm after each hidden dense layer of the critics, before the ReLU (DroQ)."""
    target_networks: bool = False
    """Bootstrap from Polyak-averaged copies of the critics (DroQ, SAC); CrossQ has none."""
    tau: float = 5e-3
    """With target_networks: target <- tau critic + (1 - tau) target, every critic update."""

    # --- optimisation --------------------------------------------------------------------
    actor_lr: float = 1e-3
    """Adam learning rate of the policy (CrossQ: 1e-3)."""
    critic_lr: float = 1e-3
    """Adam learning rate of the Q nets (CrossQ: 1e-3)."""
    alpha_lr: float = 1e-3
    """Adam learning rate of the entropy temperature's log (sb3-contrib: the same 1e-3)."""
    adam_beta1: float = 0.5
    """Adam's beta1 for the policy and the Q nets (CrossQ: 0.5; SAC, DroQ: 0.9)."""
    adam_beta2: float = 0.999
    """Adam's beta2 for the policy and the Q nets."""
    gamma: float = 0.99
    """Discount factor per control step."""
    train_batch_size: int = 256
    """Transitions per gradient step (the joint critic pass carries twice as many rows)."""
    updates_per_step: float = 1.0
    """Critic updates per sampled env step, the UTD ratio (CrossQ: 1; DroQ: 20)."""
    policy_delay: int = 3
    """The policy and the temperature step every this-many critic updates (CrossQ: 3)."""
    grad_clip: Optional[float] = None
    """Clip each optimizer's gradient global norm to this; None = off (CrossQ: off)."""
    initial_alpha: float = 1.0
    """Starting entropy temperature alpha."""
    target_entropy: Union[str, float] = "auto"
    """Entropy target of the temperature's loss; "auto" = -(action dimensions), -10 here."""

    # --- replay and sampling -------------------------------------------------------------
    replay_buffer_capacity: int = 1_000_000
    """Replay buffer size, env steps."""
    num_steps_sampled_before_learning_starts: int = 1000
    """Env steps collected before the first update (DDPG's and SAC's default)."""
    random_warmup: bool = True
    """Until learning starts, act uniformly in [-1, 1] (SB3's and sb3-contrib's warm-up)."""
    rollout_fragment_length: int = 64
    """Env steps per sub-env an env runner samples per call; its updates follow it."""
    async_sampling: bool = False
    """The remote env runners sample the next fragment while the learner updates (DDPG's)."""
    store_buffer_in_checkpoints: bool = True
    """Save the filled part of the replay buffer with each checkpoint (as DDPG, SAC)."""

    # --- the paper's modified HER (Algorithm 1): docs, defaults and bounds are HERSettings'
    her: bool = HERSettings.her
    her_window: int = HERSettings.her_window
    her_bonus: float = HERSettings.her_bonus
    fall_info_key: str = HERSettings.fall_info_key

    # --- noise added to the policy's sampled action (DDPG's connector, paper 2.6) ----------
    exploration_noise: str = "gaussian"
    """Kind of the added noise: "gaussian" (independent per step) or "ou" (correlated)."""
    gaussian_sigma: float = 0.0
    """Std of the added Gaussian noise (normalised units); 0 = the policy's own only."""
    ou_sigma: float = 0.0
    """OU scale of the added noise with exploration_noise: ou (normalised units / sqrt(s))."""
    ou_theta: float = _DDPG.ou_theta
    """OU mean attraction, 1/s (DDPG's)."""
    ou_dt: float = _DDPG.ou_dt
    """OU time step, s (the env's control step; DDPG's)."""
    adaptive_exploration: bool = False
    """Raise the added noise's scale with the wind: sigma(f) = sigma + ae_alpha max(0, f - f0)."""
    ae_alpha: float = _DDPG.ae_alpha
    """Noise scale increase per newton of wind force above the threshold, 1/N (DDPG's)."""
    ae_force_threshold_n: float = _DDPG.ae_force_threshold_n
    """Wind force above which the noise scale grows, N (DDPG's)."""
    wind_force_info_key: str = _DDPG.wind_force_info_key
    """Env info key of the measured wind force, N."""

    def __post_init__(self):
        check = SettingChecker("CrossQ")
        check.hiddens("actor_hiddens", self.actor_hiddens)
        check.hiddens("critic_hiddens", self.critic_hiddens)
        for name in ("twin_q", "batch_renorm", "actor_batch_renorm", "critic_layer_norm",
                     "target_networks", "random_warmup", "async_sampling",
                     "store_buffer_in_checkpoints", "adaptive_exploration"):
            check.boolean(name, getattr(self, name))
        check.in_range("batch_renorm_momentum", self.batch_renorm_momentum, 0.0, 1.0,
                       low_open=True)
        check.nonneg_int("batch_renorm_warmup_steps", self.batch_renorm_warmup_steps)
        check.positive("batch_renorm_eps", self.batch_renorm_eps)
        _fraction(check, "critic_dropout", self.critic_dropout)
        check.in_range("tau", self.tau, 0.0, 1.0, low_open=True)
        for name in ("actor_lr", "critic_lr", "alpha_lr", "initial_alpha", "updates_per_step",
                     "ou_theta", "ou_dt"):
            check.positive(name, getattr(self, name))
        _fraction(check, "adam_beta1", self.adam_beta1)
        _fraction(check, "adam_beta2", self.adam_beta2)
        check.in_range("gamma", self.gamma, 0.0, 1.0, low_open=True)
        check.positive_int("train_batch_size", self.train_batch_size)
        check.positive_int("policy_delay", self.policy_delay)
        check.grad_clip("grad_clip", self.grad_clip)
        if self.target_entropy != "auto" and not _is_number(self.target_entropy):
            check.fail("target_entropy", self.target_entropy, '"auto" or a number')
        if not (isinstance(self.replay_buffer_capacity, int)
                and not isinstance(self.replay_buffer_capacity, bool)
                and self.replay_buffer_capacity >= self.train_batch_size):
            check.fail("replay_buffer_capacity", self.replay_buffer_capacity,
                       f"an integer >= train_batch_size ({self.train_batch_size})")
        check.nonneg_int("num_steps_sampled_before_learning_starts",
                         self.num_steps_sampled_before_learning_starts)
        check.positive_int("rollout_fragment_length", self.rollout_fragment_length)
        check_her(check, self)
        check.one_of("exploration_noise", self.exploration_noise, EXPLORATION_NOISES)
        for name in ("gaussian_sigma", "ou_sigma", "ae_alpha", "ae_force_threshold_n"):
            check.nonneg(name, getattr(self, name))
        check.string("wind_force_info_key", self.wind_force_info_key, "a string (an env info key)")
        if self.batch_renorm is True and self.target_networks is True:
            # Bhatt et al. 2024, section 4: batch norm with target networks is unstable; the
            # joint forward pass through the critic itself is what makes it work.
            check.fail("target_networks", self.target_networks,
                       "false with batch_renorm: true (CrossQ bootstraps from the critic "
                       "itself), or set batch_renorm: false")
        check.done()

    @property
    def base_exploration_sigma(self) -> float:
        """The added noise's scale before any wind adaptation."""
        return float(self.gaussian_sigma if self.exploration_noise == "gaussian"
                     else self.ou_sigma)

    def as_dict(self) -> dict:
        return asdict(self)


#: Every setting name (what make_config accepts).
SETTINGS = tuple(f.name for f in fields(CrossQSettings))

#: DroQ over CrossQ's defaults (Hiraoka et al. 2022; Smith et al. 2022, "A Walk in the
#: Park"): dropout 0.01 and LayerNorm in the critics, target networks (tau 0.005), 20 critic
#: updates per env step with the policy stepped once per env step, SAC's Adam (lr 3e-4,
#: beta1 0.9), no batch renorm.
DROQ_PRESET = {
    "batch_renorm": False,
    "actor_batch_renorm": False,
    "critic_dropout": 0.01,
    "critic_layer_norm": True,
    "target_networks": True,
    "updates_per_step": 20.0,
    "policy_delay": 20,
    "actor_lr": 3e-4,
    "critic_lr": 3e-4,
    "alpha_lr": 3e-4,
    "adam_beta1": 0.9,
}

#: The settings the RLModule builds its nets from (CrossQConfig passes them in model_config).
MODULE_SETTINGS = ("actor_hiddens", "critic_hiddens", "twin_q", "batch_renorm",
                   "actor_batch_renorm", "batch_renorm_momentum", "batch_renorm_warmup_steps",
                   "batch_renorm_eps", "critic_dropout", "critic_layer_norm", "target_networks",
                   "initial_alpha")


def settings_of(name: str, settings: dict) -> CrossQSettings:
    """The validated settings of algorithm ``name`` ("crossq" or "droq") from a file's
    ``algorithm.settings``; unknown names raise one ValueError naming them."""
    unknown = sorted(set(settings) - set(SETTINGS))
    if unknown:
        raise ValueError(f"algorithm.settings: unknown {name} setting(s) {unknown}; "
                         f"known: {sorted(SETTINGS)}")
    base = dict(DROQ_PRESET) if name == "droq" else {}
    return CrossQSettings(**{**base, **settings})
