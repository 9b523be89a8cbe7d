"""A3C's n-step targets on tiny synthetic fragments, against hand-computed values.

Bootstrapping must use V(s_T) of the fragment's last observation when the fragment was
cut (or the episode truncated by its time limit), and 0 after a true termination.
"""
import gymnasium as gym
import numpy as np
import pytest
import torch

from ray.rllib.core.columns import Columns
from ray.rllib.core.rl_module.rl_module import RLModuleSpec
from ray.rllib.env.single_agent_episode import SingleAgentEpisode
from ray.rllib.evaluation.postprocessing import Postprocessing

from algos.a3c import A3CConfig
from algos.a3c.a3c_rl_module import A3CTorchRLModule
from algos.a3c.n_step_returns import n_step_value_targets

GAMMA = 0.9


def test_n_step_targets_pure_function_hand_computed():
    # Chunk A: 3 steps, cut by the runner (not done) -> bootstrap V(s_3) = 10.
    # Chunk B: 2 steps, terminated -> no bootstrap (its V(s_T) = 99 must be ignored).
    rewards = [1.0, 2.0, 3.0, 0.0, 1.0, 1.0, 0.0]
    values = [0.5, 0.5, 0.5, 10.0, 7.0, 7.0, 99.0]
    terminateds = [False, False, False, False, False, True, False]
    bootstrap = [False, False, False, True, False, False, True]
    got = n_step_value_targets(rewards, values, terminateds, bootstrap, GAMMA)
    r2 = 3.0 + GAMMA * 10.0
    r1 = 2.0 + GAMMA * r2
    r0 = 1.0 + GAMMA * r1
    b1 = 1.0
    b0 = 1.0 + GAMMA * b1
    np.testing.assert_allclose(got, [r0, r1, r2, 10.0, b0, b1, 99.0], rtol=1e-6)


def test_n_step_targets_reject_missing_bootstrap_row():
    with pytest.raises(ValueError, match="bootstrap row"):
        n_step_value_targets([1.0], [0.0], [False], [False], GAMMA)


def _episode(obs, rewards, terminated=False, truncated=False, t_started=0):
    n = len(rewards)
    return SingleAgentEpisode(
        observations=[np.array([o, 0.0], np.float32) for o in obs],
        actions=[0] * n,
        rewards=list(rewards),
        terminated=terminated,
        truncated=truncated,
        t_started=t_started,
        len_lookback_buffer=0,
    ).to_numpy()


def test_learner_pipeline_bootstraps_with_value_of_last_observation():
    """The real A3C learner connector on three chunks, with V(s) = 2 * s[0] + 1."""
    obs_space = gym.spaces.Box(-100.0, 100.0, (2,), np.float32)
    act_space = gym.spaces.Discrete(2)
    config = A3CConfig().training(gamma=GAMMA).rl_module(
        rl_module_spec=RLModuleSpec(
            module_class=A3CTorchRLModule,
            observation_space=obs_space,
            action_space=act_space,
            # A linear value net, so V is known exactly.
            model_config={"actor_hiddens": [4], "critic_hiddens": []},
        )
    )
    learner = config.build_learner(env=None, spaces={"default_policy": (obs_space, act_space)})
    value_layer = learner.module["default_policy"]._value_net[0]
    with torch.no_grad():
        value_layer.weight.copy_(torch.tensor([[2.0, 0.0]]))
        value_layer.bias.fill_(1.0)

    def v(s):
        return 2.0 * s + 1.0

    cut = _episode(obs=[1.0, 2.0, 3.0, 4.0], rewards=[1.0, 2.0, 3.0])  # runner cut it
    fell = _episode(obs=[5.0, 6.0, 7.0], rewards=[1.0, 1.0], terminated=True)
    timeout = _episode(obs=[8.0, 9.0], rewards=[0.5], truncated=True, t_started=399)

    batch = learner._learner_connector(
        rl_module=learner.module,
        batch={},
        episodes=[cut, fell, timeout],
        shared_data={},
        metrics=learner.metrics,
    )["default_policy"]
    targets = batch[Postprocessing.VALUE_TARGETS].numpy()
    advantages = batch[Postprocessing.ADVANTAGES].numpy()
    mask = batch[Columns.LOSS_MASK].numpy().astype(bool)

    r2 = 3.0 + GAMMA * v(4.0)  # bootstrapped from the last observation s_3 = 4
    r1 = 2.0 + GAMMA * r2
    r0 = 1.0 + GAMMA * r1
    f1 = 1.0  # terminated: nothing after the last reward
    f0 = 1.0 + GAMMA * f1
    t0 = 0.5 + GAMMA * v(9.0)  # time-limit truncation still bootstraps
    expected = np.array([r0, r1, r2, f0, f1, t0], np.float32)
    np.testing.assert_allclose(targets[mask], expected, rtol=1e-5)
    np.testing.assert_allclose(
        advantages[mask], expected - v(np.array([1.0, 2.0, 3.0, 5.0, 6.0, 8.0])), rtol=1e-5
    )
    # One bootstrap row per chunk, masked out of the loss.
    assert (~mask).sum() == 3
