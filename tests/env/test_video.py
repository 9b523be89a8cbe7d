"""The mp4 helper writes a real video of an episode."""
import gymnasium as gym
import numpy as np
import pytest

import gustwind  # noqa: F401  (registers the env)
from gustwind.video import record_episode


def test_record_episode_writes_an_mp4(tmp_path):
    imageio = pytest.importorskip("imageio.v2")
    env = gym.make("gustwind/GustyBiped-v0", wind_level=3, render_mode="rgb_array")
    try:
        path = tmp_path / "episode.mp4"
        out = record_episode(env, lambda obs: np.zeros(10, np.float32), str(path), seed=0,
                             max_steps=12)
        assert path.stat().st_size > 1000
        assert 1 <= out["steps"] <= 12
        frames = imageio.mimread(str(path))
        assert len(frames) == out["steps"] + 1
        assert frames[0].shape[:2] == (240, 320)
    finally:
        env.close()


def test_record_episode_needs_rgb_array_mode(tmp_path):
    env = gym.make("gustwind/GustyBiped-v0", wind_level=0)
    try:
        with pytest.raises(ValueError, match="rgb_array"):
            record_episode(env, lambda obs: np.zeros(10), str(tmp_path / "x.mp4"))
    finally:
        env.close()
