"""One bounds checker for every algorithm's settings (DDPG, SAC, A3C, the shared HER).

Each algorithm declares its settings once (DDPGConfig's attributes, SACSettings,
A3CSettings, algos.replay.her.HERSettings) and checks them with a SettingChecker: one line
per bad setting, naming the algorithm, the setting, its value and what to set it to; ``done``
raises them all at once, so a file with several bad settings lists every one.
"""
from __future__ import annotations

import math


class SettingChecker:
    """Collects one error line per bad setting of ``algorithm``; ``done()`` raises them."""

    def __init__(self, algorithm: str):
        self.algorithm = algorithm
        self.errors: list[str] = []

    def fail(self, name, value, want) -> None:
        self.errors.append(f"{self.algorithm} setting `{name}` = {value!r} is invalid: set it to {want}")

    def done(self) -> None:
        if self.errors:
            raise ValueError("\n".join(self.errors))

    @staticmethod
    def _number(v) -> bool:
        return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)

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
        if not (isinstance(v, int) and not isinstance(v, bool) and v > 0):
            self.fail(name, v, "an integer > 0")

    def nonneg_int(self, name, v) -> None:
        if not (isinstance(v, int) and not isinstance(v, bool) and v >= 0):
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

    def grad_clip(self, name, v) -> None:
        if v is not None and not (self._number(v) and v > 0):
            self.fail(name, v, "a positive number, or null for no clipping")

    def hiddens(self, name, v) -> None:
        if not (isinstance(v, (list, tuple)) and v
                and all(isinstance(h, int) and not isinstance(h, bool) and h > 0 for h in v)):
            self.fail(name, v, "a non-empty list of positive ints, e.g. [400, 300]")


def set_provided(config, **values) -> None:
    """Set each given attribute of ``config`` whose value is not RLlib's NotProvided: the body
    of an AlgorithmConfig.training() that names its settings at the call site."""
    from ray.rllib.algorithms.algorithm_config import NotProvided

    for name, value in values.items():
        if value is not NotProvided:
            setattr(config, name, value)


def check_info_keys(algorithm, needed: dict, algo_name: str) -> None:
    """A misspelled info key would silently turn HER off or freeze sigma: check that the
    env emits the keys (``needed``: setting name -> info key) that the switched-on features
    read, before any training; raise a one-line error listing the keys it does emit."""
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
    for setting, key in needed.items():
        if key not in keys:
            raise ValueError(
                f"{algo_name} setting `{setting}` = {key!r}: the env emits no such info key; "
                f"it emits {sorted(keys)}; set {setting} to one of them")
