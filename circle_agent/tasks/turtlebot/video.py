"""Videos of greedy rollouts, rendered by MuJoCo from the MJCF's top-down ``top`` camera.

The rollout's recorded states (position and heading per step) are put back
into a fresh physics and rendered every ``eval.video_every``-th step, with
MuJoCo's ``Renderer``: the camera is lowered until the target ring (and the
path, if it strays further) fills the frame with a margin, and the path so
far is added to each frame's scene as a trail of capsules (``mjv_connector``;
dm_control's ``physics.render`` offers no access to the scene, hence the
renderer). Written as an animated GIF, and as an MP4 too where
``imageio[ffmpeg]`` is installed. Rendering needs an OpenGL backend chosen
before the process starts: ``MUJOCO_GL=osmesa`` on a CPU-only machine
(Debian package ``libosmesa6``) or ``MUJOCO_GL=egl`` with a GPU.
"""

from __future__ import annotations

import importlib.util
import itertools
import math
import os
from pathlib import Path

import mujoco
import numpy as np
from omegaconf import DictConfig
from PIL import Image

from circle_agent.tasks.evaluation import Evaluation
from circle_agent.tasks.turtlebot.model import make_physics

RENDER_BACKENDS = ("egl", "osmesa", "glfw")
RING_MARGIN = 1.4
"""The view reaches this many ring radii from the origin (more if the path strays)."""
TRAIL_RGBA = np.array([0.25, 0.65, 1.0, 1.0], dtype=np.float32)
TRAIL_RADIUS = 0.025  # m
TRAIL_SEGMENTS = 1000  # at most, per frame (the path is subsampled beyond)


class RenderingUnavailable(RuntimeError):
    """No OpenGL backend: ``MUJOCO_GL`` is not egl, osmesa or glfw."""


def require_rendering() -> None:
    backend = os.environ.get("MUJOCO_GL", "")
    if backend not in RENDER_BACKENDS:
        raise RenderingUnavailable(
            "eval.video=true needs MUJOCO_GL=osmesa (CPU, Debian libosmesa6) or MUJOCO_GL=egl "
            f"(GPU) in the environment before the run starts (got MUJOCO_GL={backend!r})"
        )


def view_half_width(
    radius: float,
    positions: np.ndarray,
    arena_half_width: float,
    goals: np.ndarray | None = None,
) -> float:
    """Half the side of the square the frame must show, metres, about the origin: the
    ring (each commanded circle ``[R, cx, cy]`` of ``goals``) with a margin, and the path."""
    reach = float(np.abs(positions).max()) + 0.5 if len(positions) else 0.0
    rings = RING_MARGIN * radius
    if goals is not None and len(goals):
        rings = float((np.abs(goals[:, 1:]).max(axis=1) + RING_MARGIN * goals[:, 0]).max())
    return min(max(rings, reach), arena_half_width + 0.5)


def frame_the_view(model: mujoco.MjModel, half: float, width: int, height: int) -> None:
    """Lower the ``top`` camera until ``[-half, half]^2`` fills the frame (fovy is vertical)."""
    camera = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, "top")
    vertical_half = half / min(1.0, width / height)
    model.cam_pos[camera] = [
        0.0,
        0.0,
        vertical_half / math.tan(math.radians(model.cam_fovy[camera]) / 2),
    ]


def add_trail(scene: mujoco.MjvScene, path: np.ndarray) -> None:
    """Append the path ``[T, 2]`` to ``scene`` as capsules just above the floor."""
    stride = max(1, math.ceil((len(path) - 1) / TRAIL_SEGMENTS))
    points = np.column_stack([path[::stride], np.full(len(path[::stride]), 0.004)])
    zero3, eye = np.zeros(3), np.eye(3).ravel()
    for start, end in itertools.pairwise(points):
        if scene.ngeom >= scene.maxgeom:
            break
        geom = scene.geoms[scene.ngeom]
        mujoco.mjv_initGeom(geom, mujoco.mjtGeom.mjGEOM_CAPSULE, zero3, zero3, eye, TRAIL_RGBA)
        mujoco.mjv_connector(geom, mujoco.mjtGeom.mjGEOM_CAPSULE, TRAIL_RADIUS, start, end)
        scene.ngeom += 1


def render_rollout(
    env: DictConfig,
    ev: DictConfig,
    positions: np.ndarray,
    headings: np.ndarray,
    goals: np.ndarray | None = None,
) -> list[np.ndarray]:
    """Frames ``[H, W, 3]`` of the robot at ``positions [T, 2]`` facing ``headings [T, 2]``,
    with its path so far and the circle commanded at each state (``goals [T, 3]``:
    ``[R, cx, cy]``; ``None``: ``env.radius`` about the origin). ``env``, ``ev``: the
    ``env=turtlebot`` and ``eval`` groups."""
    require_rendering()
    physics = make_physics(env.radius, 1, env.physics_timestep)
    model, data = physics.model.ptr, physics.data.ptr
    half = view_half_width(env.radius, positions, env.arena_half_width, goals)
    frame_the_view(model, half, ev.video_width, ev.video_height)
    renderer = mujoco.Renderer(model, ev.video_height, ev.video_width)
    frames, ring = [], (float(env.radius), 0.0, 0.0)
    try:
        for step in range(0, len(positions), ev.video_every):
            if goals is not None and tuple(goals[step]) != ring:
                ring = tuple(float(v) for v in goals[step])
                physics.place_target_ring(ring[0], ring[1:])
            yaw = math.atan2(headings[step, 1], headings[step, 0])
            physics.place_robots(np.array([0]), positions[step : step + 1], np.array([yaw]), 0.0)
            physics.forward()
            renderer.update_scene(data, camera="top")
            add_trail(renderer.scene, positions[: step + 1])
            frames.append(renderer.render().copy())
    finally:
        renderer.close()  # release the GL context now, not in an atexit handler
        physics.free()
    return frames


def save_gif(frames: list[np.ndarray], path: Path, fps: int = 20) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    images = [Image.fromarray(frame) for frame in frames]
    images[0].save(path, save_all=True, append_images=images[1:], duration=1000 // fps, loop=0)
    return path


def can_write_mp4() -> bool:
    """Whether ``imageio`` with its ffmpeg plugin is installed (``imageio[ffmpeg]``)."""
    return all(importlib.util.find_spec(name) for name in ("imageio", "imageio_ffmpeg"))


def save_mp4(frames: list[np.ndarray], path: Path, fps: int = 20) -> Path | None:
    """An H.264 MP4 of ``frames`` through ``imageio[ffmpeg]``; ``None`` without it."""
    if not can_write_mp4():
        return None
    import imageio.v2 as imageio

    path.parent.mkdir(parents=True, exist_ok=True)
    with imageio.get_writer(path, fps=fps, codec="libx264", macro_block_size=16) as writer:
        for frame in frames:
            writer.append_data(frame)
    return path


def save_video(evaluation: Evaluation, env: DictConfig, ev: DictConfig, path: Path) -> Path:
    """A GIF of an evaluation's rollout from the top camera (``eval.video``), and the
    same as ``path`` with ``.mp4`` where ``imageio[ffmpeg]`` is installed."""
    goals = evaluation.goals
    if goals is not None:  # one per state reached; the start state has the first one
        goals = np.concatenate([goals[:1], goals])
    frames = render_rollout(env, ev, evaluation.trajectory, evaluation.headings, goals)
    save_mp4(frames, path.with_suffix(".mp4"))
    return save_gif(frames, path)
