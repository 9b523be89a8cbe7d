"""Ornstein-Uhlenbeck action noise (DDPG exploration, paper sections 2.2 and 2.6).

Euler-Maruyama discretisation of dX = theta (mu - X) dt + sigma dW, the form MathWorks'
``rlOrnsteinUhlenbeckActionNoise`` uses:

    x_{k+1} = x_k + theta (mu - x_k) dt + sigma sqrt(dt) N(0, 1)

Stationary variance sigma^2 / (2 theta) (for theta dt << 1) and lag-l autocorrelation
(1 - theta dt)^l ~ exp(-theta dt l). ``sigma`` may change from one step to the next: that is
how wind-adaptive exploration (section 2.6) raises the noise scale in strong wind.

The randomness always comes from a ``numpy.random.Generator`` passed in (no global state).
"""
from __future__ import annotations

import numpy as np


def ou_step(
    state: np.ndarray,
    *,
    theta: float,
    sigma: float,
    dt: float,
    mu: float,
    rng: np.random.Generator,
) -> np.ndarray:
    """One Euler-Maruyama step of the OU process; returns the new state (a new array)."""
    return (
        state
        + theta * (mu - state) * dt
        + sigma * np.sqrt(dt) * rng.standard_normal(state.shape)
    ).astype(np.float32)


class OrnsteinUhlenbeckNoise:
    """Stateful OU noise for one environment: ``noise()`` gives the next sample.

    One instance per (sub-)environment; ``reset()`` at each episode start.
    """

    def __init__(
        self,
        size: int,
        *,
        theta: float,
        sigma: float,
        dt: float,
        rng: np.random.Generator,
        mu: float = 0.0,
    ):
        if theta <= 0 or dt <= 0 or sigma < 0:
            raise ValueError(
                f"OU noise needs theta > 0, dt > 0, sigma >= 0; got theta={theta}, "
                f"dt={dt}, sigma={sigma}"
            )
        self.size = int(size)
        self.theta = float(theta)
        self.sigma = float(sigma)
        self.dt = float(dt)
        self.mu = float(mu)
        self.rng = rng
        self.state = np.full(self.size, self.mu, dtype=np.float32)

    def __call__(self, sigma: float | None = None) -> np.ndarray:
        """Advance one step (with noise scale ``sigma`` if given) and return the sample."""
        self.state = ou_step(
            self.state,
            theta=self.theta,
            sigma=self.sigma if sigma is None else float(sigma),
            dt=self.dt,
            mu=self.mu,
            rng=self.rng,
        )
        return self.state.copy()

    def reset(self) -> None:
        self.state = np.full(self.size, self.mu, dtype=np.float32)

    def __repr__(self) -> str:
        return (
            f"OrnsteinUhlenbeckNoise(size={self.size}, theta={self.theta}, "
            f"sigma={self.sigma}, dt={self.dt}, mu={self.mu})"
        )
