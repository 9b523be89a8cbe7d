"""A3C's n-step value targets and advantages, as a Learner ConnectorV2 piece.

For a rollout fragment s_0, a_0, r_0, ..., s_{T-1}, a_{T-1}, r_{T-1}, s_T (Mnih et al. 2016,
Algorithm S3, "n-step returns", n = the fragment length)::

    R_T = 0          if the episode terminated at step T-1 (a true termination)
        = V(s_T)     otherwise: the fragment was cut by the runner (rollout_fragment_length)
                     or the episode was truncated by its time limit
    R_t = r_t + gamma * R_{t+1},      A_t = R_t - V(s_t)

Bootstrapping from V(s_T) of the fragment's last observation (not 0) is the point: a
fragment end is not an episode end. (RLlib's IMPALA learner appears to drop this bootstrap
at fragment ends; this module does not inherit from it.)

Data layout (as RLlib's PPO GAE piece): ``AddOneTsToEpisodesAndTruncate`` first appends
one artificial row to every episode chunk, holding its last observation s_T, reward 0,
and ``LOSS_MASK`` False. That row's value prediction is the bootstrap V(s_T); the real
rows carry the chunk's ``TERMINATEDS`` flag on their last step.
"""
from __future__ import annotations

from typing import Any, Dict, List

import numpy as np
import torch

from ray.rllib.connectors.connector_v2 import ConnectorV2
from ray.rllib.core.columns import Columns
from ray.rllib.core.rl_module.apis.value_function_api import ValueFunctionAPI
from ray.rllib.evaluation.postprocessing import Postprocessing
from ray.rllib.utils.numpy import convert_to_numpy


def n_step_value_targets(
    rewards: np.ndarray,
    values: np.ndarray,
    terminateds: np.ndarray,
    bootstrap_rows: np.ndarray,
    gamma: float,
) -> np.ndarray:
    """Discounted n-step returns R_t over flat, concatenated episode chunks.

    Args:
        rewards: r_t per row (0 on bootstrap rows).
        values: V(s_t) per row; on a bootstrap row it is V(s_T) of that chunk's last obs.
        terminateds: True on the last real row of a chunk whose episode terminated.
        bootstrap_rows: True on the one artificial row closing each chunk (holds s_T).
        gamma: discount factor.

    Returns:
        R_t per row (float32); on bootstrap rows it equals ``values`` (masked from losses).
    """
    rewards = np.asarray(rewards, dtype=np.float64)
    values = np.asarray(values, dtype=np.float64)
    terminateds = np.asarray(terminateds, dtype=bool)
    bootstrap_rows = np.asarray(bootstrap_rows, dtype=bool)
    n = rewards.shape[0]
    if not (values.shape[0] == terminateds.shape[0] == bootstrap_rows.shape[0] == n):
        raise ValueError("n_step_value_targets: all inputs need the same length")
    if n and not bootstrap_rows[-1]:
        raise ValueError(
            "n_step_value_targets: the last row must be a bootstrap row "
            "(run AddOneTsToEpisodesAndTruncate first)"
        )
    targets = np.zeros(n, dtype=np.float64)
    running = 0.0
    for i in range(n - 1, -1, -1):
        if bootstrap_rows[i]:
            running = values[i]
            targets[i] = values[i]
        else:
            running = rewards[i] + gamma * (0.0 if terminateds[i] else running)
            targets[i] = running
    return targets.astype(np.float32)


class NStepAdvantages(ConnectorV2):
    """Adds VALUE_TARGETS (n-step returns) and ADVANTAGES (R_t - V(s_t)) to the batch.

    Must come last in the Learner pipeline (after ``NumpyToTensor``), with
    ``AddOneTsToEpisodesAndTruncate`` first, as RLlib's GAE piece.
    """

    def __init__(
        self,
        input_observation_space=None,
        input_action_space=None,
        *,
        gamma: float,
        standardize_advantages: bool = False,
    ):
        super().__init__(input_observation_space, input_action_space)
        self.gamma = gamma
        self.standardize_advantages = standardize_advantages

    def __call__(
        self,
        *,
        rl_module,
        episodes: List[Any],
        batch: Dict[str, Any],
        **kwargs,
    ):
        for module_id, module_batch in batch.items():
            module = rl_module[module_id]
            if not isinstance(module.unwrapped(), ValueFunctionAPI):
                continue
            if module.is_stateful():
                raise ValueError("A3C: stateful (recurrent) RLModules are not supported")
            with torch.no_grad():
                values_t = module.compute_values(module_batch)
            values = convert_to_numpy(values_t)
            targets = n_step_value_targets(
                rewards=convert_to_numpy(module_batch[Columns.REWARDS]),
                values=values,
                terminateds=convert_to_numpy(module_batch[Columns.TERMINATEDS]),
                bootstrap_rows=~convert_to_numpy(module_batch[Columns.LOSS_MASK]).astype(
                    bool
                ),
                gamma=self.gamma,
            )
            advantages = targets - values
            if self.standardize_advantages:
                mask = convert_to_numpy(module_batch[Columns.LOSS_MASK]).astype(bool)
                mean = advantages[mask].mean()
                std = max(1e-4, advantages[mask].std())
                advantages = (advantages - mean) / std
            device = values_t.device
            module_batch[Postprocessing.VALUE_TARGETS] = torch.as_tensor(
                targets, device=device
            )
            module_batch[Postprocessing.ADVANTAGES] = torch.as_tensor(
                advantages.astype(np.float32), device=device
            )
        return batch
