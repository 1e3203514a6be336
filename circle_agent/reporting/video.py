"""Videos of greedy rollouts, rendered by MuJoCo from the MJCF's top-down ``top`` camera.

The rollout's recorded states (position and heading per step) are put back
into a fresh physics and rendered with dm_control's ``physics.render``, every
``eval.video_every``-th step, into an animated GIF. Rendering needs an OpenGL
backend chosen before the process starts: ``MUJOCO_GL=osmesa`` on a CPU-only
machine (Debian package ``libosmesa6``) or ``MUJOCO_GL=egl`` with a GPU.
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np
from omegaconf import DictConfig
from PIL import Image

from circle_agent.tasks.evaluation import Evaluation
from circle_agent.tasks.turtlebot.model import make_physics

RENDER_BACKENDS = ("egl", "osmesa", "glfw")


class RenderingUnavailable(RuntimeError):
    """No OpenGL backend: ``MUJOCO_GL`` is not egl, osmesa or glfw."""


def require_rendering() -> None:
    backend = os.environ.get("MUJOCO_GL", "")
    if backend not in RENDER_BACKENDS:
        raise RenderingUnavailable(
            "eval.video=true needs MUJOCO_GL=osmesa (CPU, Debian libosmesa6) or MUJOCO_GL=egl "
            f"(GPU) in the environment before the run starts (got MUJOCO_GL={backend!r})"
        )


def render_rollout(
    env: DictConfig, ev: DictConfig, positions: np.ndarray, headings: np.ndarray
) -> list[np.ndarray]:
    """Frames ``[H, W, 3]`` of the robot at ``positions [T, 2]`` facing ``headings [T, 2]``
    (``env``, ``ev``: the ``env=turtlebot`` and ``eval`` groups)."""
    require_rendering()
    physics = make_physics(env.radius, 1, env.physics_timestep)
    frames = []
    try:
        for step in range(0, len(positions), ev.video_every):
            yaw = math.atan2(headings[step, 1], headings[step, 0])
            physics.place_robots(np.array([0]), positions[step : step + 1], np.array([yaw]), 0.0)
            physics.forward()
            frames.append(physics.render(ev.video_height, ev.video_width, camera_id="top"))
    finally:
        physics.free()  # release the GL context now, not in an atexit handler
    return frames


def save_gif(frames: list[np.ndarray], path: Path, fps: int = 20) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    images = [Image.fromarray(frame) for frame in frames]
    images[0].save(path, save_all=True, append_images=images[1:], duration=1000 // fps, loop=0)
    return path


def save_video(evaluation: Evaluation, env: DictConfig, ev: DictConfig, path: Path) -> Path:
    """A GIF of an evaluation's rollout from the top camera (``eval.video``)."""
    return save_gif(render_rollout(env, ev, evaluation.trajectory, evaluation.headings), path)
