"""One idiom for every algorithm's settings (DDPG, SAC, A3C, the shared HER).

A setting is a field of a frozen dataclass, declared once with its default, its bound and a
doc line under it (CleanRL's ``Args``)::

    actor_lr: float = setting(1e-3, "positive")
    '''Adam learning rate of the actor (MathWorks' biped DDPG).'''

The dataclasses nest by what every learner has:

    Settings                     the machinery: from_settings, flat, errors
      LearnerSettings            nets, learning rates, gamma, grad_clip        (A3C)
        OffPolicySettings        + tau, batch, replay buffer, learning starts,
                                   update ratio, async sampling, HER (nested)  (algos.off_policy)
          DDPGSettings, SACSettings                                            (their packages)

An experiment's ``algorithm.settings`` is flat (``her_bonus: 5``, not ``her: {bonus: 5}``):
the fields of a nested group are given under their own names. :meth:`Settings.from_settings`
reads that mapping, checks every field (unknown names, types, bounds, the cross-field rules
of :meth:`Settings.check`) and raises one :class:`SettingsError` listing every bad one, a
line each, ``<setting>: <what is wrong>; <what to set>`` (the experiment file's format:
``gustwind check`` prefixes the file and ``algorithms[i].settings.``). Each algorithm maps
its settings onto its RLlib config in one place (``apply``), and its config's
``validate()`` reads them back the same way, so a setting changed through RLlib's API is
checked as one from a file.
"""
from __future__ import annotations

import dataclasses
import difflib
import math
from dataclasses import dataclass, field, fields
from typing import Any, ClassVar, Mapping, Optional


class SettingsError(ValueError):
    """Bad settings of one algorithm: one ``(setting, message)`` pair each, all at once."""

    def __init__(self, algorithm: str, errors: list[tuple[str, str]]):
        self.algorithm = algorithm
        self.errors = list(errors)
        super().__init__("\n".join(f"{algorithm} settings: {name}: {message}"
                                   for name, message in self.errors))


class SettingChecker:
    """Collects one error per bad setting of ``algorithm``; ``done()`` raises them all."""

    def __init__(self, algorithm: str):
        self.algorithm = algorithm
        self.errors: list[tuple[str, str]] = []

    def error(self, name: str, message: str) -> None:
        """A free-form error of setting ``name``: what is wrong and what to set."""
        if (name, message) not in self.errors:
            self.errors.append((name, message))

    def fail(self, name, value, want) -> None:
        self.error(name, f"expected {want}, got {value!r}")

    def done(self) -> None:
        if self.errors:
            raise SettingsError(self.algorithm, self.errors)

    @staticmethod
    def _number(v) -> bool:
        return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)

    @staticmethod
    def _int(v) -> bool:
        return isinstance(v, int) and not isinstance(v, bool)

    def finite(self, name, v) -> None:
        if not self._number(v):
            self.fail(name, v, "a finite number")

    def positive(self, name, v) -> None:
        if not (self._number(v) and v > 0):
            self.fail(name, v, "a number > 0")

    def nonneg(self, name, v) -> None:
        if not (self._number(v) and v >= 0):
            self.fail(name, v, "a number >= 0")

    def boolean(self, name, v) -> None:
        if not isinstance(v, bool):
            self.fail(name, v, "true or false")

    def positive_int(self, name, v) -> None:
        if not (self._int(v) and v > 0):
            self.fail(name, v, "an integer > 0")

    def nonneg_int(self, name, v) -> None:
        if not (self._int(v) and v >= 0):
            self.fail(name, v, "an integer >= 0")

    def in_range(self, name, v, lo, hi, low_open=False) -> None:
        ok = self._number(v) and (lo < v if low_open else lo <= v) and v <= hi
        if not ok:
            self.fail(name, v, f"a number in {'(' if low_open else '['}{lo}, {hi}]")

    def one_of(self, name, v, allowed) -> None:
        if v not in allowed:
            self.fail(name, v, f"one of {list(allowed)}")

    def string(self, name, v, what="a string") -> None:
        if not (isinstance(v, str) and v):
            self.fail(name, v, what)

    def info_key(self, name, v) -> None:
        self.string(name, v, "a string (an env info key)")

    def grad_clip(self, name, v) -> None:
        if v is not None and not (self._number(v) and v > 0):
            self.fail(name, v, "a positive number, or null for no clipping")

    def hiddens(self, name, v) -> None:
        if not (isinstance(v, (list, tuple)) and v and all(self._int(h) and h > 0 for h in v)):
            self.fail(name, v, "a non-empty list of positive ints, e.g. [400, 300]")


def setting(default, check: Optional[str] = None, *args):
    """A settings field: its default and its bound, a :class:`SettingChecker` method name
    with that method's further arguments (e.g. ``setting(0.99, "in_range", 0.0, 1.0)``);
    None: any value (checked by the class's :meth:`Settings.check`)."""
    meta = {"check": (check, args)}
    if isinstance(default, (list, dict)):
        return field(default_factory=lambda: type(default)(default), metadata=meta)
    return field(default=default, metadata=meta)


def group(cls):
    """A nested group of settings (its fields are given flat, under their own names)."""
    return field(default_factory=cls, metadata={"group": True})


def _default(f: dataclasses.Field):
    if f.default is not dataclasses.MISSING:
        return f.default
    return f.default_factory()


@dataclass(frozen=True)
class Settings:
    """Base of every algorithm's settings: the flat mapping in and out, and the checks."""

    #: Names the algorithm in errors.
    ALGORITHM: ClassVar[str] = "algorithm"
    #: Settings of other algorithms that mean nothing here: name -> why (errors say so).
    NOT_APPLICABLE: ClassVar[dict] = {}

    def __post_init__(self):
        self.raise_errors()

    # --- the flat mapping ---------------------------------------------------------------
    @classmethod
    def names(cls) -> tuple[str, ...]:
        """Every setting name an experiment may give (a nested group's fields, flat)."""
        out = []
        for f in fields(cls):
            if f.metadata.get("group"):
                out.extend(f.default_factory.names())
            else:
                out.append(f.name)
        return tuple(out)

    @classmethod
    def defaults(cls) -> dict:
        """The flat mapping of every setting's default."""
        return cls._unchecked({}).flat()

    @classmethod
    def _unchecked(cls, flat: Mapping):
        """An instance from a flat mapping, without checks (from_settings checks it all)."""
        values = {}
        for f in fields(cls):
            if f.metadata.get("group"):
                values[f.name] = f.default_factory._unchecked(flat)
            else:
                values[f.name] = flat[f.name] if f.name in flat else _default(f)
        obj = object.__new__(cls)
        for name, value in values.items():
            object.__setattr__(obj, name, value)
        return obj

    @classmethod
    def from_settings(cls, settings: Optional[Mapping] = None,
                      check: Optional[SettingChecker] = None):
        """The settings in the flat mapping ``settings`` (defaults for the rest); raises one
        SettingsError listing every unknown name and every bad value. With ``check``, the
        errors go there instead (the caller adds its own and raises them all)."""
        settings = dict(settings or {})
        raise_here = check is None
        check = check or SettingChecker(cls.ALGORITHM)
        known = cls.names()
        for name in settings:
            if name in known:
                continue
            if name in cls.NOT_APPLICABLE:
                check.error(name, f"does not apply to {cls.ALGORITHM} "
                                  f"({cls.NOT_APPLICABLE[name]}); remove it")
                continue
            close = difflib.get_close_matches(str(name), known, n=1)
            hint = f"did you mean {close[0]!r}? " if close else ""
            check.error(name, f"unknown setting; {hint}allowed here: {', '.join(sorted(known))}")
        obj = cls._unchecked({k: v for k, v in settings.items() if k in known})
        obj.check(check)
        if raise_here:
            check.done()
        return obj

    def flat(self) -> dict:
        """Setting name -> value, a nested group's fields flat (the YAML's shape)."""
        out = {}
        for f in fields(self):
            value = getattr(self, f.name)
            if f.metadata.get("group"):
                out.update(value.flat())
            else:
                out[f.name] = value
        return out

    # --- checks -------------------------------------------------------------------------
    def check(self, check: SettingChecker) -> None:
        """Add a line to ``check`` for each bad setting: each field's bound, then (in
        subclasses, after ``super().check(check)``) the rules that join several fields."""
        for f in fields(self):
            value = getattr(self, f.name)
            if f.metadata.get("group"):
                value.check(check)
                continue
            kind, args = f.metadata.get("check", (None, ()))
            if kind is not None:
                getattr(check, kind)(f.name, value, *args)

    def raise_errors(self) -> None:
        check = SettingChecker(self.ALGORITHM)
        self.check(check)
        check.done()


@dataclass(frozen=True)
class LearnerSettings(Settings):
    """The settings every learner here has: its nets, learning rates, discount, clipping."""

    actor_hiddens: list = setting([400, 300], "hiddens")
    """Hidden layer widths of the actor (policy) net (paper 2.4: [400, 300])."""
    critic_hiddens: list = setting([400, 300], "hiddens")
    """Hidden layer widths of the critic (Q or value) net(s)."""
    actor_lr: float = setting(1e-3, "positive")
    """Adam learning rate of the actor (MathWorks' biped DDPG)."""
    critic_lr: float = setting(1e-3, "positive")
    """Adam learning rate of the critic(s)."""
    gamma: float = setting(0.99, "in_range", 0.0, 1.0)
    """Discount factor per control step."""
    grad_clip: Optional[float] = setting(1.0, "grad_clip")
    """Clip each optimizer's gradient global norm to this (MathWorks' GradientThreshold 1);
    null: no clipping."""


def set_attributes(config, values: Mapping[str, Any]) -> None:
    """Set each of ``values`` as an attribute of the RLlib ``config`` (what its own
    ``training()`` does for these plain settings)."""
    for name, value in values.items():
        setattr(config, name, value)


def check_info_keys(algorithm, needed: dict, algo_name: str) -> None:
    """A misspelled info key would silently turn HER off or freeze sigma: check that the
    env emits the keys (``needed``: setting name -> info key) that the switched-on features
    read, before any training; raise one SettingsError line per missing key, listing the
    keys the env does emit."""
    creator = getattr(algorithm, "env_creator", None)
    if not needed or creator is None:
        return
    try:
        env = creator(algorithm.config.env_config)
    except Exception:  # noqa: BLE001  (the env runners made it; their error is clearer)
        return
    try:
        _, info = env.reset(seed=0)
        keys = set(info)
        *_, info = env.step(env.action_space.sample())
        keys |= set(info)
    finally:
        env.close()
    check = SettingChecker(algo_name)
    for setting_name, key in needed.items():
        if key not in keys:
            check.error(setting_name, f"{key!r}: the env emits no such info key; it emits "
                                      f"{sorted(keys)}; set {setting_name} to one of them")
    check.done()
