"""OU process statistics (paper 2.2): mean reversion, stationary variance, autocorrelation."""
import math

import numpy as np
import pytest

from gustwind.ou import OrnsteinUhlenbeck

THETA, MU, SIGMA, DT = 0.15, 0.0, 0.3, 0.025


def test_mean_reverts_from_a_displaced_start_at_rate_theta():
    ou = OrnsteinUhlenbeck(THETA, MU, SIGMA, DT, np.random.default_rng(1), size=20000)
    ou.reset(x0=np.full(20000, 4.0))
    steps = 200  # 5 s: expected mean 4 e^{-0.75} = 1.89
    for _ in range(steps):
        ou.step()
    expected = MU + 4.0 * math.exp(-THETA * DT * steps)
    std_of_mean = ou.stationary_std * math.sqrt(1 - math.exp(-2 * THETA * DT * steps)) / math.sqrt(20000)
    assert abs(ou.x.mean() - expected) < 5 * std_of_mean
    assert ou.x.mean() < 4.0 * 0.5  # it really came back towards mu


def test_stationary_variance_is_sigma2_over_2theta():
    ou = OrnsteinUhlenbeck(THETA, MU, SIGMA, DT, np.random.default_rng(2), size=20000)
    ou.reset()  # stationary start
    for _ in range(100):
        ou.step()
    var = ou.x.var()
    assert var == pytest.approx(SIGMA ** 2 / (2 * THETA), rel=0.05)
    assert ou.x.mean() == pytest.approx(MU, abs=0.03)


def test_stationary_variance_holds_for_a_coarse_dt_too():
    # Exact discretisation: the law does not depend on the step, unlike Euler-Maruyama.
    ou = OrnsteinUhlenbeck(THETA, 1.0, SIGMA, 2.0, np.random.default_rng(3), size=20000)
    ou.reset(x0=np.ones(20000))
    for _ in range(30):
        ou.step()
    assert ou.x.var() == pytest.approx(SIGMA ** 2 / (2 * THETA), rel=0.05)
    assert ou.x.mean() == pytest.approx(1.0, abs=0.03)


@pytest.mark.parametrize("lag", [1, 10, 50, 200])
def test_lag_autocorrelation_is_exp_minus_theta_dt_lag(lag):
    n_paths, length = 4000, 260
    ou = OrnsteinUhlenbeck(THETA, MU, SIGMA, DT, np.random.default_rng(4), size=n_paths)
    ou.reset()
    path = np.empty((length, n_paths))
    for t in range(length):
        path[t] = ou.step()
    a, b = path[0], path[lag]
    corr = np.corrcoef(a, b)[0, 1]
    assert corr == pytest.approx(math.exp(-THETA * DT * lag), abs=0.04)
    assert ou.autocorrelation(lag) == pytest.approx(math.exp(-THETA * DT * lag))


def test_paper_figure3_lag_50_is_still_strongly_correlated():
    # The paper (Fig. 3) shows significant autocorrelation up to ~50 lags.
    ou = OrnsteinUhlenbeck(THETA, MU, SIGMA, DT, np.random.default_rng(0))
    assert ou.autocorrelation(50) > 0.8


def test_same_seed_same_path_and_different_seed_different_path():
    def path(seed):
        ou = OrnsteinUhlenbeck(THETA, MU, SIGMA, DT, np.random.default_rng(seed))
        ou.reset()
        return np.array([ou.step() for _ in range(100)])

    assert np.array_equal(path(7), path(7))
    assert not np.allclose(path(7), path(8))


def test_scalar_process_returns_floats_and_reset_at_mu():
    ou = OrnsteinUhlenbeck(THETA, 2.0, SIGMA, DT, np.random.default_rng(0))
    assert ou.reset(stationary=False) == 2.0
    assert isinstance(ou.step(), float)


@pytest.mark.parametrize("kwargs, message", [
    (dict(theta=0.0), "theta"), (dict(sigma=-1.0), "sigma"), (dict(dt=0.0), "dt"),
])
def test_bad_parameters_raise_naming_the_parameter(kwargs, message):
    args = dict(theta=THETA, mu=MU, sigma=SIGMA, dt=DT, rng=np.random.default_rng(0))
    args.update(kwargs)
    with pytest.raises(ValueError, match=message):
        OrnsteinUhlenbeck(**args)


def test_requires_a_numpy_generator_not_global_state():
    with pytest.raises(TypeError, match="Generator"):
        OrnsteinUhlenbeck(THETA, MU, SIGMA, DT, rng=np.random)
