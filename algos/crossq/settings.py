"""CrossQ's and DroQ's settings: their one home (default, one-line doc, bounds).

``crossq`` in an experiment file is :class:`CrossQSettings` as declared (Bhatt et al., ICLR
2024: batch renormalisation in the critics, no target networks, Adam beta1 0.5, policy delay
3, one update per env step); ``droq`` is :class:`DroQSettings`, the same settings with
DroQ's defaults (Hiraoka et al. 2022, as "A Walk in the Park" ran it: dropout and LayerNorm
in the critics, target networks, 20 updates per env step; :data:`DROQ_PRESET` lists the
differences). A file's settings override either; the bounds hold for both.

The shared names are algos.off_policy.OffPolicySettings' (``actor_hiddens``, ``critic_lr``,
``updates_per_step``, ``rollout_fragment_length``, the nested HER), CrossQ's own defaults
overriding them where the paper's differ; the exploration settings are DDPG's names, so a
file can switch algorithms by its ``name``.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional, Union

from algos.ddpg.ddpg import DDPGSettings
from algos.exploration import EXPLORATION_NOISES
from algos.off_policy import OffPolicySettings
from algos.settings import SettingChecker, set_attributes, setting

#: DDPG's exploration defaults (their home: DDPGSettings), shared where CrossQ adds the same
#: noise (the OU time constant and step, the wind-adaptive law, the info key).
_DDPG = DDPGSettings()

#: Rates in [0, 1): dropout, Adam's betas (checked in CrossQSettings.check).
_FRACTIONS = ("critic_dropout", "adam_beta1", "adam_beta2")


@dataclass(frozen=True)
class CrossQSettings(OffPolicySettings):
    """Every CrossQ setting an experiment YAML may give (``algorithm.settings``): the shared
    off-policy ones (algos.off_policy.OffPolicySettings; CrossQ's defaults where they differ)
    and CrossQ's own below."""

    ALGORITHM = "CrossQ"

    # --- the shared settings, CrossQ's defaults ------------------------------------------
    actor_hiddens: list = setting([256, 256], "hiddens")
    """Hidden widths of the policy net (ReLU), a squashed Gaussian as SAC's (CrossQ: 256-256)."""
    critic_hiddens: list = setting([256, 256], "hiddens")
    """Hidden widths of each Q net (ReLU); the paper's are 2048-2048, sb3-contrib's 1024-1024."""
    grad_clip: Optional[float] = setting(None, "grad_clip")
    """Clip each optimizer's gradient global norm to this; null = off (CrossQ: off)."""

    # --- networks ------------------------------------------------------------------------
    twin_q: bool = setting(True, "boolean")
    """Two Q nets, their minimum in the targets and in the actor's loss (clipped double Q)."""
    batch_renorm: bool = setting(True, "boolean")
    """Batch renormalisation before each dense layer of the critics (CrossQ's core change)."""
    actor_batch_renorm: bool = setting(True, "boolean")
    """Batch renormalisation before each dense layer of the policy net too (CrossQ's code)."""
    batch_renorm_momentum: float = setting(0.01, "in_range", 0.0, 1.0, True)
    """Weight of each training batch in batch renorm's running statistics (sbx: decay 0.99)."""
    batch_renorm_warmup_steps: int = setting(100_000, "nonneg_int")
    """Training passes per batch-renorm layer done as plain batch norm before r, d apply."""
    batch_renorm_eps: float = setting(1e-3, "positive")
    """Added to every variance batch renorm takes a square root of (CrossQ's code: 0.001)."""
    critic_dropout: float = setting(0.0)
    """Dropout rate in [0, 1) after each hidden dense layer of the critics, training mode
    only (DroQ: 0.01)."""
    critic_layer_norm: bool = setting(False, "boolean")
    """LayerNorm after each hidden dense layer of the critics, before the ReLU (DroQ)."""
    target_networks: bool = setting(False, "boolean")
    """Bootstrap from Polyak-averaged copies of the critics (tau; DroQ, SAC); CrossQ has none."""
    policy_average_tau: float = setting(0.0, "in_range", 0.0, 1.0)
    """0: off. Else an averaged copy of the policy (its weights and batch-renorm statistics),
    moved toward it by this rate after every policy step (Polyak/EMA), is the deterministic
    policy: checkpoint tests, evaluation and export use it; exploration still samples from
    the online policy (DDPG's policy_average_tau)."""

    # --- optimisation --------------------------------------------------------------------
    alpha_lr: float = setting(1e-3, "positive")
    """Adam learning rate of the entropy temperature's log (sb3-contrib: the same 1e-3)."""
    adam_beta1: float = setting(0.5)
    """Adam's beta1 in [0, 1) for the policy and the Q nets (CrossQ: 0.5; SAC, DroQ: 0.9)."""
    adam_beta2: float = setting(0.999)
    """Adam's beta2 in [0, 1) for the policy and the Q nets."""
    policy_delay: int = setting(3, "positive_int")
    """The policy and the temperature step every this-many critic updates (CrossQ: 3)."""
    initial_alpha: float = setting(1.0, "positive")
    """Starting entropy temperature alpha."""
    target_entropy: Union[str, float] = setting("auto")
    """Entropy target of the temperature's loss; "auto" = -(action dimensions), -10 here."""
    random_warmup: bool = setting(True, "boolean")
    """Until learning starts, act uniformly in [-1, 1] (SB3's and sb3-contrib's warm-up)."""

    # --- noise added to the policy's sampled action (DDPG's connector, paper 2.6) ----------
    exploration_noise: str = setting("gaussian", "one_of", EXPLORATION_NOISES)
    """Kind of the added noise: "gaussian" (independent per step) or "ou" (correlated)."""
    gaussian_sigma: float = setting(0.0, "nonneg")
    """Std of the added Gaussian noise (normalised units); 0 = the policy's own only."""
    ou_sigma: float = setting(0.0, "nonneg")
    """OU scale of the added noise with exploration_noise: ou (normalised units / sqrt(s))."""
    ou_theta: float = setting(_DDPG.ou_theta, "positive")
    """OU mean attraction, 1/s (DDPG's)."""
    ou_dt: float = setting(_DDPG.ou_dt, "positive")
    """OU time step, s (the env's control step; DDPG's)."""
    adaptive_exploration: bool = setting(False, "boolean")
    """Raise the added noise's scale with the wind: sigma(f) = sigma + ae_alpha max(0, f - f0)."""
    ae_alpha: float = setting(_DDPG.ae_alpha, "nonneg")
    """Noise scale increase per newton of wind force above the threshold, 1/N (DDPG's)."""
    ae_force_threshold_n: float = setting(_DDPG.ae_force_threshold_n, "nonneg")
    """Wind force above which the noise scale grows, N (DDPG's)."""
    wind_force_info_key: str = setting(_DDPG.wind_force_info_key, "info_key")
    """Env info key of the measured wind force, N."""

    def check(self, check: SettingChecker) -> None:
        super().check(check)
        for name in _FRACTIONS:
            value = getattr(self, name)
            if not (SettingChecker._number(value) and 0.0 <= value < 1.0):
                check.fail(name, value, "a number in [0, 1)")
        target = self.target_entropy
        if target != "auto" and not (SettingChecker._number(target)):
            check.fail("target_entropy", target, '"auto" or a number')
        if self.batch_renorm is True and self.target_networks is True:
            # Bhatt et al. 2024, section 4: batch norm with target networks is unstable; the
            # joint forward pass through the critic itself is what makes it work.
            check.error("target_networks", "true with batch_renorm: true (CrossQ "
                        "bootstraps from the critic itself); set target_networks: false, or "
                        "batch_renorm: false")

    @property
    def base_exploration_sigma(self) -> float:
        """The added noise's scale before any wind adaptation."""
        return float(self.gaussian_sigma if self.exploration_noise == "gaussian"
                     else self.ou_sigma)

    def apply(self, config):
        """The one path onto the RLlib config (algos.crossq.CrossQConfig): every setting an
        attribute of its own (the net settings reach the RLModule through
        CrossQConfig's model_config, :data:`MODULE_SETTINGS`)."""
        set_attributes(config, self.rllib_attributes())
        return config


@dataclass(frozen=True)
class DroQSettings(CrossQSettings):
    """DroQ over CrossQ's defaults (Hiraoka et al. 2022; Smith et al. 2022, "A Walk in the
    Park"): dropout 0.01 and LayerNorm in the critics, target networks (tau 0.005), 20 critic
    updates per env step with the policy stepped once per env step, SAC's Adam (lr 3e-4,
    beta1 0.9), no batch renorm."""

    ALGORITHM = "DroQ"

    batch_renorm: bool = setting(False, "boolean")
    """Batch renormalisation in the critics (DroQ: none)."""
    actor_batch_renorm: bool = setting(False, "boolean")
    """Batch renormalisation in the policy net (DroQ: none)."""
    critic_dropout: float = setting(0.01)
    """Dropout rate in [0, 1) after each hidden dense layer of the critics (DroQ: 0.01)."""
    critic_layer_norm: bool = setting(True, "boolean")
    """LayerNorm after each hidden dense layer of the critics, before the ReLU (DroQ)."""
    target_networks: bool = setting(True, "boolean")
    """Bootstrap from Polyak-averaged copies of the critics (tau; DroQ)."""
    updates_per_step: float = setting(20.0, "positive")
    """Critic updates per sampled env step, the UTD ratio (DroQ: 20)."""
    policy_delay: int = setting(20, "positive_int")
    """The policy and the temperature step every this-many critic updates (DroQ: 20, once per
    env step)."""
    actor_lr: float = setting(3e-4, "positive")
    """Adam learning rate of the policy (DroQ: SAC's 3e-4)."""
    critic_lr: float = setting(3e-4, "positive")
    """Adam learning rate of the Q nets (DroQ: SAC's 3e-4)."""
    alpha_lr: float = setting(3e-4, "positive")
    """Adam learning rate of the entropy temperature's log (DroQ: SAC's 3e-4)."""
    adam_beta1: float = setting(0.9)
    """Adam's beta1 in [0, 1) (DroQ: SAC's 0.9)."""


#: Every setting name (what make_config accepts).
SETTINGS = CrossQSettings.names()

#: DroQ's defaults where they differ from CrossQ's (DroQSettings is their home).
DROQ_PRESET = {name: value for name, value in DroQSettings.defaults().items()
               if value != CrossQSettings.defaults()[name]}

#: The settings the RLModule builds its nets from (CrossQConfig passes them in model_config).
MODULE_SETTINGS = ("actor_hiddens", "critic_hiddens", "twin_q", "batch_renorm",
                   "actor_batch_renorm", "batch_renorm_momentum", "batch_renorm_warmup_steps",
                   "batch_renorm_eps", "critic_dropout", "critic_layer_norm", "target_networks",
                   "initial_alpha", "policy_average_tau")

#: Algorithm name in experiment files -> its settings class.
SETTINGS_OF = {"crossq": CrossQSettings, "droq": DroQSettings}
