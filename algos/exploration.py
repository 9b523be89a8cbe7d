"""DDPG's and CrossQ's exploration: OU (or Gaussian) action noise per sub-env, and
wind-adaptive scale (paper 2.6).

Roles (RLlib's new API stack):
- ``OUNoiseConnector`` (module-to-env ConnectorV2 piece, runs in every EnvRunner): adds an
  OU sample to each sub-env's deterministic action, then clips to [-1, 1] (the normalised
  action space the actor's tanh covers). Off when ``explore=False`` (evaluation). The
  noise state, its Generator and the scale to use live in the episode's ``custom_data``,
  so each sub-env has its own process, a new episode starts a fresh one at mu, and an
  episode cut into chunks (``episode.cut()`` deep-copies custom_data) continues seamlessly.
- ``AdaptiveExplorationCallback`` (RLlibCallback): ``on_episode_step`` runs after each env
  step and before the next action, so the scale it stores from that step's measured wind
  force, sigma(f) = sigma_base + alpha max(0, f - f_threshold), is the one the connector
  uses for that sub-env's next action. It also gives each new episode its own seeded
  noise Generator (SeedSequence of config.seed, env-runner index, sub-env index, episode
  count), so runs are reproducible and sub-envs and env runners draw independent noise.
  With ``adaptive_exploration=False`` the scale stays sigma_base.
- The scale used for each action is logged by the connector as EXPLORATION_SIGMA (mean
  over the iteration's env steps, in result["env_runners"]).
"""
from __future__ import annotations

from typing import Any, List, Optional

import numpy as np

from ray.rllib.callbacks.callbacks import RLlibCallback
from ray.rllib.connectors.connector_v2 import ConnectorV2
from ray.rllib.core.columns import Columns

from algos.metrics import EXPLORATION_SIGMA
from algos.noise import ou_step

#: custom_data keys of a SingleAgentEpisode.
OU_STATE_KEY = "ddpg_ou_state"
OU_SIGMA_KEY = "ddpg_ou_sigma"
OU_RNG_KEY = "ddpg_ou_rng"

#: The kinds of exploration noise: temporally correlated OU, or independent Gaussian.
EXPLORATION_NOISES = ("ou", "gaussian")


def adaptive_sigma(
    wind_force_n: float, *, sigma_base: float, alpha: float, force_threshold_n: float
) -> float:
    """sigma(f) = sigma_base + alpha * max(0, f - f_threshold)   (paper 2.6)."""
    return float(sigma_base + alpha * max(0.0, float(wind_force_n) - force_threshold_n))


class OUNoiseConnector(ConnectorV2):
    """Adds per-episode OU noise to the actions of every sub-env (see module doc)."""

    def __init__(
        self,
        input_observation_space=None,
        input_action_space=None,
        *,
        theta: float,
        sigma: float,
        dt: float,
        seed: Optional[int] = None,
        kind: str = "ou",
        **kwargs,
    ):
        super().__init__(input_observation_space, input_action_space, **kwargs)
        if kind not in EXPLORATION_NOISES:
            raise ValueError(f"exploration_noise: {kind!r} is not one of {list(EXPLORATION_NOISES)}")
        self.theta, self.sigma, self.dt = float(theta), float(sigma), float(dt)
        self.kind = kind
        #: Warm-up: actions uniform in [-1, 1] instead of actor + noise (set_uniform_actions).
        self.uniform = False
        # Fallback stream for episodes the callback did not seed (no DDPG callback).
        self._fallback_rng = np.random.default_rng(seed)

    def __call__(self, *, rl_module, batch, episodes: List[Any], explore=None,
                 shared_data=None, metrics=None, **kwargs):
        if not explore:
            return batch
        by_id = {ep.id_: ep for ep in episodes}
        sigmas = []

        def add_noise(action, eps_id, agent_id, module_id):
            episode = by_id.get(eps_id)
            if episode is None:
                # The row of an episode that ended on the last step: the vector env
                # resets that sub-env and discards this action, so it needs no noise.
                return action
            data = episode.custom_data
            sigma = data.get(OU_SIGMA_KEY, self.sigma)
            rng = data.get(OU_RNG_KEY) or self._fallback_rng
            if self.uniform:
                return rng.uniform(-1.0, 1.0, np.shape(action)).astype(np.float32)
            if self.kind == "gaussian":
                noise = sigma * rng.standard_normal(np.shape(action))
            else:
                noise = data.get(OU_STATE_KEY)
                if noise is None:
                    noise = np.zeros(np.shape(action), dtype=np.float32)
                noise = ou_step(noise, theta=self.theta, sigma=sigma, dt=self.dt, mu=0.0, rng=rng)
                data[OU_STATE_KEY] = noise
            sigmas.append(sigma)
            return np.clip(action + noise, -1.0, 1.0).astype(np.float32)

        self.foreach_batch_item_change_in_place(batch, column=Columns.ACTIONS, func=add_noise)
        if metrics is not None and sigmas:
            metrics.log_value(EXPLORATION_SIGMA, float(np.mean(sigmas)), window=1000)
        return batch


def set_uniform_actions(env_runner, on: bool) -> None:
    """Switch an EnvRunner's noise connector(s) to uniform random actions (warm-up) or back."""
    pipeline = getattr(env_runner, "_module_to_env", None)
    for connector in getattr(pipeline, "connectors", []) or []:
        if isinstance(connector, OUNoiseConnector):
            connector.uniform = bool(on)


class AdaptiveExplorationCallback(RLlibCallback):
    """Seeds each episode's noise and, if enabled, sets sigma(f) from the wind force."""

    def __init__(self):
        super().__init__()
        self._episodes_created = 0

    def on_episode_created(self, *, episode, env_runner=None, env_index=0, **kwargs):
        cfg = env_runner.config if env_runner is not None else None
        seed = getattr(cfg, "seed", None)
        worker = getattr(env_runner, "worker_index", 0) or 0
        # The runner's lifetime env steps (restored with its state) tell a resumed run or a
        # restarted runner, whose episode counter starts at 0 again, from the run's start:
        # without them it would replay the noise streams of the first episodes.
        lifetime = int(getattr(env_runner, "num_env_steps_sampled_lifetime", 0) or 0)
        if seed is None:
            rng = np.random.default_rng()
        else:
            ss = np.random.SeedSequence(
                entropy=int(seed),
                spawn_key=(worker, int(env_index), self._episodes_created, lifetime),
            )
            rng = np.random.default_rng(ss)
        self._episodes_created += 1
        episode.custom_data[OU_RNG_KEY] = rng
        if cfg is not None and hasattr(cfg, "base_exploration_sigma"):
            episode.custom_data[OU_SIGMA_KEY] = cfg.base_exploration_sigma

    def on_episode_start(self, *, episode, env_runner=None, **kwargs):
        # The reset's info carries the first wind reading; it sets the first action's scale.
        self.on_episode_step(episode=episode, env_runner=env_runner)

    def on_episode_step(self, *, episode, env_runner=None, **kwargs):
        cfg = env_runner.config if env_runner is not None else None
        if cfg is None or not getattr(cfg, "adaptive_exploration", False):
            return
        info = episode.get_infos(-1)
        force = info.get(cfg.wind_force_info_key) if isinstance(info, dict) else None
        if force is None:
            return  # no sensor reading this step: keep the last scale
        episode.custom_data[OU_SIGMA_KEY] = adaptive_sigma(
            float(np.linalg.norm(force)),
            sigma_base=cfg.base_exploration_sigma,
            alpha=cfg.ae_alpha,
            force_threshold_n=cfg.ae_force_threshold_n,
        )


def insert_exploration_noise(pipeline, config):
    """Put the exploration noise connector (:class:`OUNoiseConnector`: uniform actions
    during the random warm-up, the added wind-adaptive noise after it) into a module-to-env
    ``pipeline``, on the normalised action, before it is unsquashed to the env's bounds.
    ``config`` is a DDPG or CrossQ config. Returns the pipeline."""
    from ray.rllib.connectors.module_to_env import NormalizeAndClipActions

    noise = OUNoiseConnector(theta=config.ou_theta, sigma=config.base_exploration_sigma,
                             dt=config.ou_dt, seed=config.seed, kind=config.exploration_noise)
    try:
        pipeline.insert_before(NormalizeAndClipActions, noise)
    except ValueError:
        pipeline.append(noise)
    return pipeline
