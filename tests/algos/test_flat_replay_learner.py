"""The flat-replay learner base (algos.flat_replay_learner) carries a learner that is neither
DDPG nor SAC: one with no target networks and several updates per call, written in a few
lines on DDPG's networks. Its loop bookkeeping (torch conversion, counts, the non-finite
guard) is the base's."""
import gymnasium as gym
import numpy as np
import pytest
import torch

from algos.ddpg import make_config
from algos.flat_replay_learner import FlatReplayLearner, PolyakUpdate, fused_adam

OBS = gym.spaces.Box(-1, 1, (3,), np.float32)
ACT = gym.spaces.Box(-1, 1, (2,), np.float32)


class RegressionLearner(FlatReplayLearner):
    """Q(s, a) regressed onto the reward alone: no targets, no actor step."""

    ALGORITHM = "toy"
    NON_FINITE_FIX = "a smaller critic_lr"

    def configure_optimizers_for_module(self, module_id, config=None):
        params = list(self._module[module_id].critic.parameters())
        self.register_optimizer(module_id=module_id, optimizer_name="critic",
                                optimizer=fused_adam(params), params=params,
                                lr_or_lr_schedule=config.critic_lr)

    def train_on_batches(self, module_id, batches, sampled_lifetime):
        module = self._module[module_id].unwrapped()
        opt = self.get_optimizer(module_id, "critic")
        losses = []
        for i in range(batches["obs"].shape[0]):
            loss = torch.mean((module.critic(batches["obs"][i], batches["actions"][i])
                               - batches["rewards"][i]) ** 2)
            opt.zero_grad(set_to_none=True)
            loss.backward()
            opt.step()
            losses.append(float(loss.detach()))
        return {"qf_loss": sum(losses) / len(losses), "num_critic_steps": len(losses)}


def _learner(**settings):
    config = make_config(actor_hiddens=[8], critic_hiddens=[8], critic_lr=0.05,
                         train_batch_size=4, **settings).environment(
        observation_space=OBS, action_space=ACT)
    config.learners(learner_class=RegressionLearner)
    return config.build_learner()


def _arrays(rng, updates):
    return {"obs": rng.uniform(-1, 1, (updates, 4, 3)).astype(np.float32),
            "actions": rng.uniform(-1, 1, (updates, 4, 2)).astype(np.float32),
            "rewards": np.full((updates, 4), 0.5, np.float32),
            "next_obs": rng.uniform(-1, 1, (updates, 4, 3)).astype(np.float32),
            "terminateds": np.zeros((updates, 4), np.float32)}


def test_a_learner_without_targets_trains_many_updates_per_call():
    learner = _learner()
    rng = np.random.default_rng(0)
    first = learner.update_from_arrays(_arrays(rng, 20))
    assert first["num_updates"] == 20 and first["num_critic_steps"] == 20
    for _ in range(5):
        last = learner.update_from_arrays(_arrays(rng, 20))
    assert last["qf_loss"] < first["qf_loss"] / 4  # it learns the constant reward
    assert learner._last_finite == {"qf_loss": round(last["qf_loss"], 6)}  # counts not kept


def test_a_non_finite_loss_is_one_line_naming_the_algorithm_the_updates_and_the_fix():
    learner = _learner()
    rng = np.random.default_rng(1)
    learner.update_from_arrays(_arrays(rng, 3))
    bad = _arrays(rng, 2)
    bad["rewards"][1, 0] = np.inf
    with pytest.raises(FloatingPointError) as info:
        learner.update_from_arrays(bad)
    message = str(info.value)
    assert "\n" not in message
    assert message.startswith("toy update 4-5: non-finite loss (qf_loss ")
    assert "last finite losses {'qf_loss'" in message and message.endswith("a smaller critic_lr")


def test_a_learner_must_implement_the_update():
    class NoUpdate(FlatReplayLearner):
        pass

    with pytest.raises(TypeError, match="train_on_batches"):
        NoUpdate(config=make_config())


def test_polyak_roundings_differ_only_in_the_last_bits_and_an_unknown_one_is_an_error():
    torch.manual_seed(0)
    online = torch.nn.Linear(50, 50)
    targets = [torch.nn.Linear(50, 50) for _ in range(2)]
    targets[1].load_state_dict(targets[0].state_dict())
    for target, rounding in zip(targets, ("lerp", "rllib")):
        PolyakUpdate([(online, target)], rounding=rounding)(0.005)
    a, b = targets[0].weight.detach(), targets[1].weight.detach()
    torch.testing.assert_close(a, b, rtol=1e-6, atol=1e-7)
    with pytest.raises(ValueError, match="rounding 'exact'"):
        PolyakUpdate([(online, targets[0])], rounding="exact")


class RecordingLearner(RegressionLearner):
    """The regression learner, keeping the batches it was handed."""

    def train_on_batches(self, module_id, batches, sampled_lifetime):
        self.seen = {k: v.cpu().numpy() for k, v in batches.items()}
        return super().train_on_batches(module_id, batches, sampled_lifetime)


# A reflection of the toy spaces: obs (a, b, c) -> (-a, c, b), action (u, v) -> (v, -u).
MIRROR = {"obs_source": [0, 2, 1], "obs_sign": [-1.0, 1.0, 1.0],
          "action_source": [1, 0], "action_sign": [1.0, -1.0]}


def _mirroring_learner(seed=0, maps=MIRROR):
    config = make_config(actor_hiddens=[8], critic_hiddens=[8], train_batch_size=4,
                         mirror_augmentation=True).environment(
        observation_space=OBS, action_space=ACT).debugging(seed=seed)
    config.mirror_maps = maps
    config.learners(learner_class=RecordingLearner)
    return config.build_learner()


def test_mirror_augmentation_trains_on_each_transition_or_its_mirror_image():
    arrays = _arrays(np.random.default_rng(2), 50)
    arrays["rewards"] = np.random.default_rng(3).normal(size=(50, 4)).astype(np.float32)
    learner = _mirroring_learner()
    learner.update_from_arrays(arrays)
    seen = learner.seen
    mirrored_obs = arrays["obs"][..., [0, 2, 1]] * np.array([-1, 1, 1], np.float32)
    flipped = np.all(seen["obs"] == mirrored_obs, axis=-1)
    kept = np.all(seen["obs"] == arrays["obs"], axis=-1)
    assert np.all(flipped ^ kept)  # each transition whole: one or the other
    assert 70 < flipped.sum() < 130  # about half of the 200
    mirrored_next = arrays["next_obs"][..., [0, 2, 1]] * np.array([-1, 1, 1], np.float32)
    mirrored_act = arrays["actions"][..., [1, 0]] * np.array([1, -1], np.float32)
    assert np.array_equal(seen["next_obs"][flipped], mirrored_next[flipped])
    assert np.array_equal(seen["actions"][flipped], mirrored_act[flipped])
    assert np.array_equal(seen["actions"][kept], arrays["actions"][kept])
    for key in ("rewards", "terminateds"):
        assert np.array_equal(seen[key], arrays[key])
    # The draws follow the seed.
    again = _mirroring_learner()
    again.update_from_arrays(arrays)
    assert np.array_equal(again.seen["obs"], seen["obs"])
    other = _mirroring_learner(seed=1)
    other.update_from_arrays(arrays)
    assert not np.array_equal(other.seen["obs"], seen["obs"])


def test_mirror_augmentation_without_maps_is_one_line_naming_the_fix():
    with pytest.raises(ValueError) as info:
        _mirroring_learner(maps=None)
    assert "mirror_augmentation" in str(info.value) and "gustwind.symmetry.mirror_maps()" in str(info.value)
    assert "\n" not in str(info.value)


def test_sac_mirrors_only_on_the_flat_replay_path():
    from algos.sac import make_config as sac_config

    with pytest.raises(ValueError, match="mirror_augmentation.*flat_replay: false"):
        sac_config(mirror_augmentation=True, flat_replay=False)
    sac_config(mirror_augmentation=True)
