"""The learner side of the flat-replay loop: what every off-policy learner here shares.

:func:`algos.off_policy.flat_replay_training_step` samples ready numpy batches from the flat
replay buffer and calls the learner's ``update_from_arrays(arrays, sampled_lifetime)`` once
per chunk of up to ``UPDATES_PER_CHUNK`` updates. :class:`FlatReplayLearner` is that call's
one implementation (SB3's ``OffPolicyAlgorithm.train()`` shape: the loop and its bookkeeping
here, the update itself abstract)::

    update_from_arrays(arrays, sampled_lifetime)          the loop's one call per chunk
      batches = arrays_to_torch(arrays)                   numpy (U, B, ...) -> torch, once
      stats   = train_on_batches(module_id, batches,      abstract: U sequential updates,
                                 sampled_lifetime)          their mean losses as floats
      check_finite(stats)                                 a non-finite loss stops the trial
      after_updates(module_id, sampled_lifetime, stats)   hook (schedules, metrics); no-op
      -> stats + {"num_updates": U}

and the pieces an update is built from: :func:`fused_adam` (the optimizer every learner
registers) and :class:`PolyakUpdate` (soft target updates, for learners that have targets).

A new learner (DDPG, ``algos/ddpg/ddpg_learner.py``, and SAC, ``algos/sac/fast_learner.py``,
are the two examples) subclasses this and overrides:

- ``configure_optimizers_for_module`` (RLlib's): register one :func:`fused_adam` per group
  of parameters with ``self.register_optimizer``;
- ``train_on_batches``: the U updates. ``batches[k][i]`` is update ``i``'s batch of key ``k``
  (obs, actions, rewards, next_obs, terminateds). Return a flat dict of float means; keys
  that start with ``num_`` are counts (e.g. ``num_actor_updates``), not averaged by the loop
  and not checked for finiteness;
- optionally ``build`` (call ``super().build()`` first), e.g. to make target networks, and
  ``after_updates``.

An RLlib learner class that keeps its own ``Learner.update`` path as well goes first in the
bases (``class GustSACTorchLearner(SACTorchLearner, FlatReplayLearner)``), so that its loss
is not replaced by this class's ``compute_loss_for_module`` (which refuses that path).

Nothing here assumes target networks, one update per env step or one critic: a learner
without targets never makes a :class:`PolyakUpdate`, and the update-to-data ratio is the
algorithm's ``updates_per_step`` (the loop hands over ``updates_per_step`` x new env steps
updates, 20 per step as readily as 1), so a learner whose critics see s and s' in one pass
or whose targets are its online nets fits the same call.
"""
from __future__ import annotations

import abc
import itertools
from typing import Dict, Iterable, Tuple

import numpy as np

from ray.rllib.core import DEFAULT_MODULE_ID
from ray.rllib.core.learner.torch.torch_learner import TorchLearner
from ray.rllib.utils.framework import try_import_torch

from algos.subnormals import flush_subnormals

torch, nn = try_import_torch()

#: The mirror_augmentation draws' random stream (apart from the learners' torch streams).
MIRROR_STREAM = 7_001
#: Result key of the number of updates a call ran (the loop weights the means by it).
NUM_UPDATES = "num_updates"
#: Keys that start with this are counts, not means (not averaged, not checked for finiteness).
COUNT_PREFIX = "num_"


def fused_adam(params, **adam_kwargs) -> "torch.optim.Adam":
    """``torch.optim.Adam(params, **adam_kwargs)`` with its fused kernel where torch has one
    for these tensors (CPU since torch 2.4): the same update as the per-tensor loop with less
    Python per step (docs/algorithms.md has the measured saving)."""
    try:
        return torch.optim.Adam(params, fused=True, **adam_kwargs)
    except (RuntimeError, TypeError, ValueError):
        return torch.optim.Adam(params, **adam_kwargs)


class PolyakUpdate:
    """target <- tau online + (1 - tau) target for every floating tensor (parameters and
    buffers) of every (online, target) module pair, one foreach op per call (SB3's
    ``polyak_update``). The tensors are gathered once, when it is made: make it where the
    updates of a chunk start (``train_on_batches``), call it per soft update.

    ``rounding`` picks the float arithmetic, so that each learner keeps the exact numbers of
    the update it implements: ``"lerp"``, ``target + tau (online - target)`` in one
    ``torch.lerp`` (DDPG's); ``"rllib"``, the two products rounded, then summed, as RLlib's
    ``update_target_network`` computes it (SAC's, which matches RLlib's own SAC update)."""

    def __init__(self, pairs: Iterable[Tuple["nn.Module", "nn.Module"]], *,
                 rounding: str = "lerp"):
        if rounding not in ("lerp", "rllib"):
            raise ValueError(f"PolyakUpdate: rounding {rounding!r}; use 'lerp' or 'rllib'")
        self.rounding = rounding
        self.online, self.target = [], []
        for main_net, target_net in pairs:
            # A target is a copy of its online net: their tensors pair up in order.
            for main_t, target_t in zip(
                    itertools.chain(main_net.parameters(), main_net.buffers()),
                    itertools.chain(target_net.parameters(), target_net.buffers())):
                if target_t.is_floating_point():
                    self.online.append(main_t)
                    self.target.append(target_t)

    @torch.no_grad()
    def __call__(self, tau: float) -> None:
        if self.rounding == "lerp":
            torch._foreach_lerp_(self.target, self.online, tau)
        else:
            scaled = torch._foreach_mul(self.online, tau)
            torch._foreach_mul_(self.target, 1 - tau)
            torch._foreach_add_(self.target, scaled)


def decayed_lr_fraction(sampled_lifetime: int, decay_env_steps: int, final_fraction: float) -> float:
    """The share of the set learning rates in force after ``sampled_lifetime`` env steps:
    1 falling linearly to ``final_fraction`` at ``decay_env_steps`` (0: no decay), then flat."""
    if decay_env_steps <= 0:
        return 1.0
    done = min(max(sampled_lifetime, 0) / decay_env_steps, 1.0)
    return 1.0 - (1.0 - final_fraction) * done


def set_decayed_lr(*optimizers_and_lrs, sampled_lifetime: int, decay_env_steps: int,
                   final_fraction: float) -> None:
    """Set each optimizer's learning rate to its set rate x :func:`decayed_lr_fraction`
    (lr_decay_env_steps); nothing changes while the decay is off."""
    if decay_env_steps <= 0:
        return
    share = decayed_lr_fraction(sampled_lifetime, decay_env_steps, final_fraction)
    for optimizer, lr in optimizers_and_lrs:
        for group in optimizer.param_groups:
            group["lr"] = float(lr) * share


class FlatReplayLearner(TorchLearner):
    """A TorchLearner trained by ``update_from_arrays`` on the flat replay buffer's batches
    (see the module docstring for what a subclass overrides)."""

    #: Names the algorithm in errors.
    ALGORITHM = "off-policy"
    #: What the non-finite-loss error tells a person to change.
    NON_FINITE_FIX = "lower learning rates or grad_clip set"

    def build(self) -> None:
        # This thread does the torch work: flush subnormal floats here (algos.subnormals).
        flush_subnormals()
        super().build()
        #: Updates run so far (numbers the updates in the non-finite error).
        self._num_updates_run = 0
        #: The last chunk's finite means (for the error message of a non-finite one).
        self._last_finite: Dict[str, float] = {}
        #: mirror_augmentation: the reflection's (source index, sign) of obs and actions.
        self._mirror = self._mirror_maps()

    def seeded_generator(self, stream: int) -> "torch.Generator":
        """A torch generator on the learner's device for a random stream of the update's own
        (e.g. TD3's target-policy noise), seeded from the config's seed plus ``stream`` (fresh
        entropy without a seed), so that it does not share torch's global state."""
        seed = getattr(self.config, "seed", None)
        generator = torch.Generator(device=self._device)
        generator.manual_seed(int(seed) + stream if seed is not None
                              else int(np.random.SeedSequence().entropy % (2 ** 63)))
        return generator

    def _mirror_maps(self):
        """The config's mirror_maps as arrays where mirror_augmentation is on, else None."""
        if not getattr(self.config, "mirror_augmentation", False):
            return None
        maps = getattr(self.config, "mirror_maps", None)
        if not maps:
            raise ValueError(
                "mirror_augmentation: the config has no mirror_maps (the env's reflection: "
                "obs_source, obs_sign, action_source, action_sign); set config.mirror_maps, "
                "e.g. gustwind.symmetry.mirror_maps(), or mirror_augmentation: false")
        seed = getattr(self.config, "seed", None)
        self._mirror_rng = np.random.default_rng(
            None if seed is None else [int(seed), MIRROR_STREAM])
        return {k: np.asarray(maps[k], dtype=np.float32 if k.endswith("sign") else np.int64)
                for k in ("obs_source", "obs_sign", "action_source", "action_sign")}

    def mirrored(self, arrays: Dict[str, np.ndarray]) -> Dict[str, np.ndarray]:
        """``arrays`` with each transition, independently with probability 1/2, replaced by
        its mirror image (obs, actions and next_obs reflected; rewards and ends kept)."""
        m = self._mirror
        flip = self._mirror_rng.random(arrays["obs"].shape[:-1]) < 0.5
        out = dict(arrays)
        for key, source, sign in (("obs", "obs_source", "obs_sign"),
                                  ("next_obs", "obs_source", "obs_sign"),
                                  ("actions", "action_source", "action_sign")):
            x = arrays[key]
            out[key] = np.where(flip[..., None], x[..., m[source]] * m[sign], x).astype(
                x.dtype, copy=False)
        return out

    def arrays_to_torch(self, arrays: Dict[str, np.ndarray]) -> Dict[str, "torch.Tensor"]:
        """The buffer's numpy arrays as torch tensors on the learner's device (one copy each)."""
        return {k: torch.from_numpy(np.ascontiguousarray(v)).to(self._device)
                for k, v in arrays.items()}

    def update_from_arrays(self, arrays: Dict[str, np.ndarray], sampled_lifetime: int = 0,
                           module_id=None) -> Dict[str, float]:
        """Run ``U`` sequential updates on arrays shaped (U, batch, ...) (keys: obs, actions,
        rewards, next_obs, terminateds); returns the update's mean losses and counts."""
        module_id = module_id or DEFAULT_MODULE_ID
        if self._mirror is not None:
            arrays = self.mirrored(arrays)
        batches = self.arrays_to_torch(arrays)
        num_updates = int(batches["obs"].shape[0])
        timestep = int(sampled_lifetime)
        stats = self.train_on_batches(module_id, batches, timestep)
        self._num_updates_run += num_updates
        self.check_finite(stats, num_updates)
        self.after_updates(module_id, timestep, stats)
        return {**stats, NUM_UPDATES: num_updates}

    @abc.abstractmethod
    def train_on_batches(self, module_id, batches: Dict[str, "torch.Tensor"],
                         sampled_lifetime: int) -> Dict[str, float]:
        """Run ``batches["obs"].shape[0]`` sequential updates of module ``module_id``
        (``sampled_lifetime``: env steps sampled so far, for schedules); return their mean
        losses (floats) and any counts (keys ``num_...``)."""

    def after_updates(self, module_id, sampled_lifetime: int, stats: Dict[str, float]) -> None:
        """Called after a chunk's updates passed the finiteness check (schedules, metrics)."""

    # RLlib's generic Learner.update(batch=...) path: abstract in TorchLearner, not used by the
    # flat-replay loop. A learner that keeps RLlib's own path too (GustSAC's, with
    # flat_replay: false) lists that RLlib learner class before this one in its bases.
    def compute_loss_for_module(self, *, module_id, config, batch, fwd_out):
        raise NotImplementedError(
            f"{type(self).__name__} trains through update_from_arrays (the flat-replay "
            "loop, algos.off_policy), not Learner.update(batch=...)")

    def check_finite(self, stats: Dict[str, float], num_updates: int) -> None:
        """Raise one line naming the updates and the last finite losses if a mean is not
        finite: the weights are no longer trusted, so the trial stops rather than train on."""
        means = {k: v for k, v in stats.items() if not k.startswith(COUNT_PREFIX)}
        if all(np.isfinite(v) for v in means.values()):
            self._last_finite = {k: round(v, 6) for k, v in means.items()}
            return
        last = self._num_updates_run
        shown = ", ".join(f"{k} {v}" for k, v in means.items())
        raise FloatingPointError(
            f"{self.ALGORITHM} update {last - num_updates + 1}-{last}: non-finite loss "
            f"({shown}); last finite losses {self._last_finite}; the weights are no longer "
            f"trusted: resume from the last checkpoint (gustwind train --resume) with "
            f"{self.NON_FINITE_FIX}")
