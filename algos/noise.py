"""Ornstein-Uhlenbeck action noise (DDPG exploration, paper sections 2.2 and 2.6).

Euler-Maruyama discretisation of dX = theta (mu - X) dt + sigma dW, the form MathWorks'
``rlOrnsteinUhlenbeckActionNoise`` uses:

    x_{k+1} = x_k + theta (mu - x_k) dt + sigma sqrt(dt) N(0, 1)

The exploration connector (algos.exploration) calls :func:`ou_step` once per action
with each sub-env's state, which lives in its episode.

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
