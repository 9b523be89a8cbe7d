"""make_config, validate() errors, callback composition, Tune registration."""
import pytest

from ray.rllib.callbacks.callbacks import RLlibCallback

from algos.ddpg import DDPG_CALLBACKS, SETTINGS, DDPGConfig, make_config
from algos.exploration import AdaptiveExplorationCallback
from algos.registry import build_algorithm_config


class RunnerCallback(RLlibCallback):
    pass


def test_make_config_defaults_follow_mathworks_and_paper():
    c = make_config()
    assert isinstance(c, DDPGConfig)
    assert (c.actor_hiddens, c.critic_hiddens) == ([400, 300], [400, 300])
    assert (c.gamma, c.tau, c.train_batch_size_per_learner) == (0.99, 5e-3, 256)
    assert (c.actor_lr, c.critic_lr, c.grad_clip) == (1e-3, 1e-3, 1.0)
    assert (c.actor_weight_decay, c.critic_weight_decay) == (1e-5, 2e-4)
    assert (c.her, c.her_window, c.her_bonus) == (False, 20, 10.0)
    assert (c.ae_alpha, c.ae_force_threshold_n, c.adaptive_exploration) == (0.3, 0.35, False)
    assert (c.fall_info_key, c.wind_force_info_key) == ("fell", "wind_force_n")
    assert c.replay_buffer_capacity == 1_000_000


def test_make_config_applies_every_setting_name():
    c = make_config(train_batch_size=64, her=True, adaptive_exploration=True, ou_sigma=0.2,
                    rollout_fragment_length=16, actor_hiddens=[32, 32])
    assert c.train_batch_size_per_learner == 64 and c.her and c.adaptive_exploration
    assert c.ou_sigma == 0.2 and c.rollout_fragment_length == 16 and c.actor_hiddens == [32, 32]
    assert "her_window" in SETTINGS and "updates_per_step" in SETTINGS
    assert build_algorithm_config("ddpg", {"tau": 0.01}).tau == 0.01


def test_unknown_setting_is_named():
    with pytest.raises(ValueError, match="ou_sigmaa"):
        make_config(ou_sigmaa=0.2)


@pytest.mark.parametrize(
    "setting, value",
    [("tau", 0.0), ("gamma", 1.5), ("her_window", -1), ("actor_hiddens", []),
     ("ou_theta", 0.0), ("grad_clip", -1.0), ("train_batch_size", 0), ("critic_lr", -1e-3),
     ("her_bonus", float("nan")), ("her_bonus", "10"), ("fall_info_key", "")],
)
def test_make_config_and_validate_name_the_setting(setting, value):
    with pytest.raises(ValueError, match=f"^DDPG settings: {setting}: expected "):
        make_config(**{setting: value})
    # set through RLlib's own API, validate() reads it back and checks it the same way
    attribute = setting.replace("train_batch_size", "train_batch_size_per_learner")
    c = make_config().environment("Pendulum-v1").training(**{attribute: value})
    with pytest.raises(ValueError, match=f"^DDPG settings: {setting}: expected "):
        c.validate()


def test_every_bad_setting_is_one_line_all_at_once():
    with pytest.raises(ValueError) as info:
        make_config(tau=0.0, ou_sigmaa=0.2, her_window=-1)
    lines = str(info.value).splitlines()
    assert lines == [
        "DDPG settings: ou_sigmaa: unknown setting; did you mean 'ou_sigma'? allowed here: "
        + ", ".join(sorted(SETTINGS)),
        "DDPG settings: tau: expected a number in (0.0, 1.0], got 0.0",
        "DDPG settings: her_window: expected an integer >= 0, got -1",
    ]


def test_ddpg_callback_survives_runner_callbacks():
    c = make_config()
    assert c.callbacks_class == list(DDPG_CALLBACKS)
    c.callbacks(callbacks_class=[RunnerCallback])
    assert c.callbacks_class == [AdaptiveExplorationCallback, RunnerCallback]
    c.callbacks(callbacks_class=RunnerCallback)  # a single class, too
    assert c.callbacks_class == [AdaptiveExplorationCallback, RunnerCallback]
    c.callbacks_class = [RunnerCallback]  # direct assignment is repaired by validate()
    c.environment("Pendulum-v1").validate()
    assert c.callbacks_class == [AdaptiveExplorationCallback, RunnerCallback]
    # and through the dict round trip the runner / Tune use
    c.training(her=True, ou_sigma=0.25)
    d = DDPGConfig().update_from_dict(c.to_dict())
    assert AdaptiveExplorationCallback in d.callbacks_class
    assert d.her is True and d.ou_sigma == 0.25


def test_registered_for_tune():
    from ray.tune.registry import get_trainable_cls

    from algos.ddpg import DDPG

    assert get_trainable_cls("DDPG") is DDPG
