"""Write an mp4 of one episode (TinyRenderer frames, imageio-ffmpeg)."""
from __future__ import annotations

import os
from typing import Callable

import numpy as np


def record_episode(env, policy: Callable[[np.ndarray], np.ndarray], path: str, *,
                   seed: int | None = None, max_steps: int | None = None,
                   fps: int | None = None) -> dict:
    """Run ``policy`` (obs -> action) for one episode of ``env`` and write frames to ``path``.

    ``env`` must have been made with ``render_mode="rgb_array"`` (a gymnasium wrapper around
    a GustyBipedEnv is fine). Returns a summary: steps, return, the last step's info and the
    path. imageio is imported here only, so the env itself never needs it.
    """
    import imageio.v2 as imageio  # lazily: only video writing needs it

    if getattr(env, "render_mode", None) != "rgb_array":
        raise ValueError("record_episode needs an env made with render_mode='rgb_array', got "
                         f"render_mode={getattr(env, 'render_mode', None)!r}")
    fps = fps or env.metadata.get("render_fps", 40)
    directory = os.path.dirname(os.path.abspath(path))
    os.makedirs(directory, exist_ok=True)
    from gustwind.rollout import run_episode

    with imageio.get_writer(path, fps=fps, codec="libx264", macro_block_size=8) as writer:
        episode = run_episode(env, policy, seed=seed, max_steps=max_steps,
                              on_step=lambda obs, info: writer.append_data(env.render()))
    return {"steps": episode.steps, "return": episode.total_return, "info": episode.info,
            "path": path}
