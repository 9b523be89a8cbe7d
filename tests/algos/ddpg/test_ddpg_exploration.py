"""OU action noise, sigma(f), and the adaptive-exploration callback on a remote env runner."""
import gymnasium as gym
import numpy as np
import pytest

from ray.rllib.core.columns import Columns
from ray.rllib.env.single_agent_episode import SingleAgentEpisode

from algos.exploration import (
    OU_RNG_KEY,
    OU_SIGMA_KEY,
    OUNoiseConnector,
    adaptive_sigma,
)
from algos.metrics import EXPLORATION_SIGMA
from algos.noise import ou_step


def _ou_series(n_steps, size, *, theta, sigma, dt, seed, start=0.0):
    rng, x, out = np.random.default_rng(seed), np.full(size, start, np.float32), []
    for _ in range(n_steps):
        x = ou_step(x, theta=theta, sigma=sigma, dt=dt, mu=0.0, rng=rng)
        out.append(x)
    return np.array(out)


# --- OU statistics ---------------------------------------------------------------------
def test_ou_stationary_variance_and_autocorrelation():
    theta, sigma, dt = 0.5, 0.3, 0.1
    xs = _ou_series(200_000, 1, theta=theta, sigma=sigma, dt=dt, seed=1)[1000:, 0]
    phi = 1 - theta * dt
    var_exact = sigma**2 * dt / (1 - phi**2)  # discrete-time stationary variance
    assert abs(xs.mean()) < 0.03
    assert xs.var() == pytest.approx(var_exact, rel=0.05)
    assert var_exact == pytest.approx(sigma**2 / (2 * theta), rel=0.03)  # continuous limit
    xc = xs - xs.mean()
    for lag in (1, 10, 30):
        acf = np.dot(xc[:-lag], xc[lag:]) / np.dot(xc, xc)
        assert acf == pytest.approx(phi**lag, abs=0.03)


def test_ou_mean_reversion():
    x = _ou_series(10, 20_000, theta=1.0, sigma=0.2, dt=0.05, seed=2, start=5.0)[-1]
    assert x.mean() == pytest.approx(5.0 * 0.95**10, abs=0.01)


def test_ou_same_seed_same_noise():
    a = _ou_series(5, 3, theta=0.15, sigma=0.2, dt=1.0, seed=7)
    b = _ou_series(5, 3, theta=0.15, sigma=0.2, dt=1.0, seed=7)
    np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize(
    "force, expected",
    [(0.0, 0.1), (0.2, 0.1), (0.35, 0.1), (0.442, 0.1 + 0.3 * 0.092), (0.706, 0.1 + 0.3 * 0.356), (2.35, 0.7)],
)
def test_sigma_of_force(force, expected):
    assert adaptive_sigma(force, sigma_base=0.1, alpha=0.3, force_threshold_n=0.35) == pytest.approx(expected)


# --- the connector: one process per sub-env --------------------------------------------
def _episodes(n, seed):
    eps = []
    for i in range(n):
        ep = SingleAgentEpisode()
        ep.custom_data[OU_RNG_KEY] = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(0, i, 0)))
        eps.append(ep)
    return eps


def _run_connector(conn, episodes, steps, explore=True):
    out = []
    for _ in range(steps):
        batch = {Columns.ACTIONS: {(ep.id_,): [np.zeros(1, np.float32)] for ep in episodes}}
        batch = conn(rl_module=None, batch=batch, episodes=episodes, explore=explore)
        out.append([batch[Columns.ACTIONS][(ep.id_,)][0][0] for ep in episodes])
    return np.array(out)


def test_connector_noise_independent_per_sub_env_and_reproducible():
    conn = OUNoiseConnector(theta=0.5, sigma=0.2, dt=0.1)
    x = _run_connector(conn, _episodes(2, seed=3), 5000)
    assert np.std(x[:, 0]) > 0.05 and np.std(x[:, 1]) > 0.05
    assert abs(np.corrcoef(x[:, 0], x[:, 1])[0, 1]) < 0.15
    y = _run_connector(OUNoiseConnector(theta=0.5, sigma=0.2, dt=0.1), _episodes(2, seed=3), 5000)
    np.testing.assert_array_equal(x, y)


def test_connector_scale_from_episode_and_no_noise_without_explore():
    conn = OUNoiseConnector(theta=2.0, sigma=0.05, dt=0.1)
    low, high = _episodes(2, seed=4)
    high.custom_data[OU_SIGMA_KEY] = 0.4
    x = _run_connector(conn, [low, high], 3000)
    assert np.std(x[:, 1]) / np.std(x[:, 0]) == pytest.approx(8.0, rel=0.15)
    z = _run_connector(conn, [low, high], 10, explore=False)
    assert np.all(z == 0.0)
    # a new episode (fresh custom_data) starts its process at mu = 0: first step is tiny
    fresh = _run_connector(conn, _episodes(200, seed=5), 1)
    assert np.std(fresh) == pytest.approx(0.05 * np.sqrt(0.1), rel=0.2)


def test_gaussian_connector_noise_is_independent_per_step_with_std_sigma():
    conn = OUNoiseConnector(theta=1.0, sigma=0.1, dt=0.025, kind="gaussian")
    x = _run_connector(conn, _episodes(2, seed=6), 4000)
    assert np.std(x[:, 0]) == pytest.approx(0.1, rel=0.05)
    lag1 = np.corrcoef(x[:-1, 0], x[1:, 0])[0, 1]
    assert abs(lag1) < 0.05  # OU at theta dt = 0.025 would be ~0.975
    ou = _run_connector(OUNoiseConnector(theta=1.0, sigma=0.1, dt=0.025), _episodes(1, seed=6), 4000)
    assert np.corrcoef(ou[:-1, 0], ou[1:, 0])[0, 1] > 0.9
    with pytest.raises(ValueError, match="exploration_noise"):
        OUNoiseConnector(theta=1.0, sigma=0.1, dt=0.025, kind="pink")


# --- the callback, on a remote env runner, with a toy env reporting a controlled force ---
def _force_env_class():
    """Defined in a function so Ray ships it by value to the env-runner process."""

    class ForceEnv(gym.Env):
        """Obs is constant (so the actor's action is constant); info reports the wind
        force: 0 N for the first half of the episode, `high_force_n` after."""

        observation_space = gym.spaces.Box(-1, 1, (1,), np.float32)
        action_space = gym.spaces.Box(-1, 1, (1,), np.float32)

        def __init__(self, config=None):
            self.high = float((config or {}).get("high_force_n", 1.35))
            self.t = 0

        def _info(self):
            return {"wind_force_n": 0.0 if self.t < 100 else self.high}

        def reset(self, *, seed=None, options=None):
            self.t = 0
            return np.zeros(1, np.float32), self._info()

        def step(self, action):
            self.t += 1
            return np.zeros(1, np.float32), 0.0, False, self.t >= 200, self._info()

    return ForceEnv


def _noise_by_half(episodes):
    low, high = [], []
    for ep in episodes:
        a = np.asarray(ep.get_actions())[:, 0]
        n = len(a)
        if n == 200:
            low.append(a[30:100])
            high.append(a[130:200])
    return np.concatenate(low), np.concatenate(high)


def _config(adaptive, num_env_runners):
    from algos.ddpg import make_config

    return (
        make_config(adaptive_exploration=adaptive, ou_theta=5.0, ou_sigma=0.05, ou_dt=0.05,
                    ae_alpha=0.3, ae_force_threshold_n=0.35, actor_hiddens=[8], critic_hiddens=[8])
        .environment(_force_env_class(), env_config={"high_force_n": 1.35})
        .env_runners(num_env_runners=num_env_runners, num_envs_per_env_runner=2)
        .debugging(seed=11)
    )


def test_callback_changes_noise_on_remote_env_runner(ray_local):
    algo = _config(True, 1).build_algo()
    try:
        group = algo.env_runner_group
        episodes = group.foreach_env_runner(
            lambda er: er.sample(num_timesteps=800, explore=True), local_env_runner=False
        )[0]
        metrics = group.foreach_env_runner(lambda er: er.get_metrics(), local_env_runner=False)[0]
        det = group.foreach_env_runner(
            lambda er: er.sample(num_timesteps=50, explore=False), local_env_runner=False
        )[0]
    finally:
        algo.stop()
    low, high = _noise_by_half(episodes)
    # sigma 0.05 at 0 N, 0.05 + 0.3 * (1.35 - 0.35) = 0.35 at 1.35 N: 7x the spread
    ratio = np.std(high) / np.std(low)
    assert 4.0 < ratio < 10.0, ratio
    # the logged scale is the mean over the steps: about half at 0.05, half at 0.35
    assert float(metrics[EXPLORATION_SIGMA]) == pytest.approx(0.2, abs=0.03)
    # evaluation-style sampling (explore=False) applies no noise
    acts = np.concatenate([np.asarray(ep.get_actions())[:, 0] for ep in det])
    assert np.ptp(acts) < 1e-6


def test_no_adaptive_exploration_keeps_sigma_base(ray_local):
    algo = _config(False, 0).build_algo()
    try:
        er = algo.env_runner
        episodes = er.sample(num_timesteps=800, explore=True)
        metrics = er.get_metrics()
    finally:
        algo.stop()
    low, high = _noise_by_half(episodes)
    assert 0.6 < np.std(high) / np.std(low) < 1.6
    assert float(metrics[EXPLORATION_SIGMA]) == pytest.approx(0.05)


def test_a_restarted_or_resumed_env_runner_draws_new_noise_streams():
    # The episode counter of a new callback (restarted runner, resumed run) starts at 0
    # again; the runner's restored lifetime env steps keep its streams apart from the run's
    # first episodes, while a fresh run with the same seed repeats its own streams.
    from types import SimpleNamespace

    from algos.exploration import AdaptiveExplorationCallback

    def first_draw(lifetime):
        runner = SimpleNamespace(config=SimpleNamespace(seed=7, ou_sigma=0.1, base_exploration_sigma=0.1),
                                 worker_index=1, num_env_steps_sampled_lifetime=lifetime)
        episode = SingleAgentEpisode()
        AdaptiveExplorationCallback().on_episode_created(episode=episode, env_runner=runner, env_index=0)
        return episode.custom_data[OU_RNG_KEY].standard_normal()

    assert first_draw(0) == first_draw(0)
    assert first_draw(0) != first_draw(12_345)
