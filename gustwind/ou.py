"""The Ornstein-Uhlenbeck process (paper 2.2), pure numpy, exact discretisation.

dX = theta (mu - X) dt + sigma dW. Sampled every ``dt`` the exact transition is Gaussian:
X[t+dt] = mu + (X[t] - mu) e^{-theta dt} + sigma sqrt((1 - e^{-2 theta dt}) / (2 theta)) N(0, 1),
so the statistics (stationary variance sigma^2 / (2 theta), lag-k autocorrelation
e^{-theta dt k}) hold for any dt, unlike the Euler-Maruyama step.
"""
from __future__ import annotations

import math

import numpy as np


class OrnsteinUhlenbeck:
    """A (possibly vector-valued) OU process stepped at a fixed ``dt``.

    Randomness comes only from the ``rng`` (a ``numpy.random.Generator``) passed in, so a
    seed reproduces the path. ``reset()`` starts it at ``x0`` or, by default, from the
    stationary distribution.
    """

    def __init__(self, theta: float, mu: float, sigma: float, dt: float,
                 rng: np.random.Generator, size: int | None = None):
        if not theta > 0:
            raise ValueError(f"theta must be > 0 (mean reversion per unit time), got {theta!r}")
        if sigma < 0:
            raise ValueError(f"sigma must be >= 0, got {sigma!r}")
        if not dt > 0:
            raise ValueError(f"dt must be > 0, got {dt!r}")
        if not isinstance(rng, np.random.Generator):
            raise TypeError("rng must be a numpy.random.Generator (np.random.default_rng(seed))")
        self.theta, self.mu, self.sigma, self.dt = float(theta), float(mu), float(sigma), float(dt)
        self.rng = rng
        self.size = size
        self._decay = math.exp(-self.theta * self.dt)
        self._step_std = self.sigma * math.sqrt((1.0 - self._decay ** 2) / (2.0 * self.theta))
        self.x = self.mu if size is None else np.full(size, self.mu)

    @property
    def stationary_std(self) -> float:
        """Standard deviation of the stationary distribution, sigma / sqrt(2 theta)."""
        return self.sigma / math.sqrt(2.0 * self.theta)

    def autocorrelation(self, lag: int) -> float:
        """Theoretical autocorrelation at ``lag`` steps, exp(-theta dt lag)."""
        return math.exp(-self.theta * self.dt * lag)

    def reset(self, x0=None, stationary: bool = True):
        """Restart at ``x0``, else (``stationary``) a draw from the stationary law, else at mu."""
        if x0 is not None:
            self.x = float(x0) if self.size is None else np.array(x0, dtype=float).reshape(
                self.size)
        elif stationary:
            self.x = self.mu + self.stationary_std * self.rng.standard_normal(self.size)
        else:
            self.x = self.mu if self.size is None else np.full(self.size, self.mu)
        if self.size is None:
            self.x = float(self.x)
        return self.x

    def step(self):
        """Advance by dt and return the new value."""
        noise = self.rng.standard_normal(self.size)
        self.x = self.mu + (self.x - self.mu) * self._decay + self._step_std * noise
        if self.size is None:
            self.x = float(self.x)
        return self.x

    __call__ = step

    def __repr__(self) -> str:
        return (f"OrnsteinUhlenbeck(theta={self.theta}, mu={self.mu}, sigma={self.sigma}, "
                f"dt={self.dt}, size={self.size})")
