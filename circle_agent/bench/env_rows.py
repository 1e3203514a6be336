"""Rows 1-5: raw dm_control, raw MuJoCo (one robot and the batched model),
``DMControlWrapper``, the task's env, the collector."""

from __future__ import annotations

import time
from collections.abc import Callable

import mujoco
import numpy as np
from omegaconf import DictConfig

from circle_agent.dqn.collector import make_collector
from circle_agent.tasks.registry import load_domain, make_task


def raw_dm_control(cfg: DictConfig, steps: int) -> Callable[[], int]:
    env = load_domain("turtlebot", max_steps=None, physics_timestep=cfg.env.physics_timestep)
    env.reset()
    action = np.array([0.1])

    def run() -> int:
        for _ in range(steps):
            env.step(action)
        return steps

    return run


def raw_mujoco(cfg: DictConfig, steps: int) -> Callable[[], int]:
    """Control steps per second if the physics were all there is."""
    env = load_domain("turtlebot", max_steps=None, physics_timestep=cfg.env.physics_timestep)
    env.reset()
    model, data = env.physics.model.ptr, env.physics.data.ptr
    substeps = round(cfg.env.control_timestep / cfg.env.physics_timestep)

    def run() -> int:
        for _ in range(steps):
            mujoco.mj_step(model, data, substeps)
        return steps

    return run


def raw_mujoco_batched(cfg: DictConfig, steps: int) -> Callable[[], int]:
    """Robot steps per second of ``mj_step`` alone on the task's ``env.num_robots``-robot
    model, the same substeps: the physics floor of rows 4b and 5 (frames are robot steps).

    The model is the one the training env builds; the robots drive with the
    wheel speeds of one control step (omega 0.1), held. One robot trains on the
    single-robot model (``DMControlWrapper``), whose floor is row 2's.
    """
    if cfg.env.num_robots == 1:
        return raw_mujoco(cfg, steps)
    robots = make_task(cfg).make_env().base_env.robots
    robots.reset()
    robots.step(np.full(robots.num_robots, 0.1))
    model, data = robots.physics.model.ptr, robots.physics.data.ptr

    def run() -> int:
        for _ in range(steps):
            mujoco.mj_step(model, data, robots.n_sub_steps)
        return steps * robots.num_robots

    return run


def rollout_rate(env, steps: int) -> Callable[[], int]:
    env.rollout(10, break_when_any_done=False)

    def run() -> int:
        data = env.rollout(steps, break_when_any_done=False)
        return data.numel()

    return run


def bare_env_rate(cfg: DictConfig, steps: int) -> Callable[[], int]:
    """Frames per second of the training env without its transforms (``MultiRobotEnv`` on
    ``env.num_robots`` robots; ``DMControlWrapper`` for one), float omegas drawn from its
    action spec: with rows 2b and 4b it splits the env's cost into the physics, TorchRL's
    env step and the transforms."""
    return rollout_rate(make_task(cfg).make_env().base_env, steps)


def collector_rate(cfg: DictConfig, policy, batches: int) -> Callable[[], tuple[int, float]]:
    """Frames and seconds of iterating a fresh collector of a ``collector=sync``
    config, built as training builds it (construction not timed); ``policy``
    acts from the first frame (no random warm-up), ``None``: uniform random actions."""
    cfg = cfg.copy()
    cfg.collector.init_random_frames = 0
    make_env = make_task(cfg).make_env

    def run() -> tuple[int, float]:
        total = cfg.collector.frames_per_batch * batches
        collector = make_collector(cfg.collector, make_env, policy, cfg.seed, total_frames=total)
        start = time.perf_counter()
        frames = sum(data.numel() for data in collector)
        elapsed = time.perf_counter() - start
        collector.shutdown()
        return frames, elapsed

    return run
