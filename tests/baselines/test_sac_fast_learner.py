"""The fast SAC update (algos.sac.fast_learner) is RLlib's SAC update: from the same state
and torch seed, one update_from_arrays gives the parameters RLlib's Learner.update gives."""
import copy

import gymnasium as gym
import numpy as np
import pytest
import torch

from algos.sac import make_config
from ray.rllib.core.columns import Columns
from ray.rllib.policy.sample_batch import MultiAgentBatch, SampleBatch
from ray.rllib.utils.metrics import NUM_ENV_STEPS_SAMPLED_LIFETIME

OBS = gym.spaces.Box(-1, 1, (5,), np.float32)
ACT = gym.spaces.Box(-1, 1, (2,), np.float32)


def _learner(target_network_update_freq=None, **settings):
    config = make_config(actor_hiddens=[16, 16], critic_hiddens=[16, 16], train_batch_size=8,
                         **settings).environment(observation_space=OBS, action_space=ACT)
    if target_network_update_freq is not None:  # RLlib's own setting, not a gustwind one
        config.training(target_network_update_freq=target_network_update_freq)
    return config.build_learner(env=None, spaces={"__env__": (OBS, ACT), "default_policy": (OBS, ACT)})


def _arrays(seed=0, n=8):
    rng = np.random.default_rng(seed)
    return {
        "obs": rng.standard_normal((n, 5)).astype(np.float32),
        "actions": rng.uniform(-1, 1, (n, 2)).astype(np.float32),
        "rewards": rng.standard_normal(n).astype(np.float32) * 3,
        "next_obs": rng.standard_normal((n, 5)).astype(np.float32),
        "terminateds": (rng.random(n) < 0.3).astype(np.float32),
    }


@pytest.mark.parametrize("grad_clip", [None, 0.05])
def test_one_fast_update_equals_rllibs_learner_update(grad_clip):
    rllib, fast = _learner(grad_clip=grad_clip), _learner(grad_clip=grad_clip)
    fast.set_state(copy.deepcopy(rllib.get_state()))
    start = copy.deepcopy(fast.module["default_policy"].state_dict())
    a = _arrays()
    batch = SampleBatch({Columns.OBS: a["obs"], Columns.ACTIONS: a["actions"],
                         Columns.REWARDS: a["rewards"], Columns.NEXT_OBS: a["next_obs"],
                         Columns.TERMINATEDS: a["terminateds"], "n_step": np.ones(8, np.float32),
                         "weights": np.ones(8, np.float32)})
    torch.manual_seed(123)
    rllib.update(batch=MultiAgentBatch({"default_policy": batch}, env_steps=8),
                 timesteps={NUM_ENV_STEPS_SAMPLED_LIFETIME: 100})
    torch.manual_seed(123)
    out = fast.update_from_arrays({k: v[None] for k, v in a.items()}, 100)
    assert out["num_updates"] == 1 and np.isfinite(out["qf_loss"])
    ref = rllib.module["default_policy"].state_dict()
    got = fast.module["default_policy"].state_dict()
    assert ref.keys() == got.keys()
    for k in ref:
        np.testing.assert_allclose(got[k].numpy(), ref[k].numpy(), rtol=1e-5, atol=1e-6, err_msg=k)
    np.testing.assert_allclose(float(fast.curr_log_alpha["default_policy"]),
                               float(rllib.curr_log_alpha["default_policy"]), rtol=1e-6)
    # The update moved the policy and both critics (equality above is not a no-op).
    for prefix in ("pi", "qf.", "qf_twin."):
        assert any(not torch.equal(start[k], got[k]) for k in got if k.startswith(prefix)), prefix


def test_many_fast_updates_in_one_call_train_every_net():
    learner = _learner()
    module = learner.module["default_policy"]
    start = copy.deepcopy(module.state_dict())
    a = _arrays(n=8)
    out = learner.update_from_arrays({k: np.stack([v] * 5) for k, v in a.items()}, 200)
    assert out["num_updates"] == 5
    after = module.state_dict()
    for prefix in ("pi", "qf", "qf_twin", "target_qf"):
        assert any(not torch.equal(start[k], after[k]) for k in after if k.startswith(prefix)), prefix


@pytest.mark.parametrize("update_freq", [0, 50])
def test_a_call_of_three_updates_equals_three_rllib_updates(update_freq):
    """The per-call target updates and schedules: three updates in one call (one env-step
    count) give RLlib's parameters after three Learner.update calls at that count, with the
    targets synced after every update (freq 0) or only after the first (freq 50 < 100)."""
    settings = dict(target_network_update_freq=update_freq)
    rllib, fast = _learner(**settings), _learner(**settings)
    fast.set_state(copy.deepcopy(rllib.get_state()))
    start = copy.deepcopy(fast.module["default_policy"].state_dict())
    arrays = [_arrays(seed=s) for s in range(3)]
    torch.manual_seed(7)
    for a in arrays:
        batch = SampleBatch({Columns.OBS: a["obs"], Columns.ACTIONS: a["actions"],
                             Columns.REWARDS: a["rewards"], Columns.NEXT_OBS: a["next_obs"],
                             Columns.TERMINATEDS: a["terminateds"],
                             "n_step": np.ones(8, np.float32), "weights": np.ones(8, np.float32)})
        rllib.update(batch=MultiAgentBatch({"default_policy": batch}, env_steps=8),
                     timesteps={NUM_ENV_STEPS_SAMPLED_LIFETIME: 100})
    torch.manual_seed(7)
    out = fast.update_from_arrays({k: np.stack([a[k] for a in arrays]) for k in arrays[0]}, 100)
    assert out["num_updates"] == 3
    ref = rllib.module["default_policy"].state_dict()
    got = fast.module["default_policy"].state_dict()
    for k in ref:
        np.testing.assert_allclose(got[k].numpy(), ref[k].numpy(), rtol=1e-5, atol=1e-6, err_msg=k)
    assert fast.last_update_ts_by_mid["default_policy"] == 100
    # The targets moved in both cases (from the one sync or the three).
    assert any(not torch.equal(start[k], got[k]) for k in got if k.startswith("target_qf."))
