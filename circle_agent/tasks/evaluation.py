"""What a greedy evaluation gives, and the ``eval`` config group it follows.

Every task turns one greedy rollout into an :class:`Evaluation`: the return,
the task's metrics (``metrics.success`` says whether it counts, e.g.
``circling`` or ``optimal``; ``metrics.score`` ranks the others) and the path.
:func:`greedy_rollout` is the TorchRL way of driving that rollout
(``env.rollout`` under ``ExplorationType.DETERMINISTIC``), which every task
offers; a task may step its own physics faster (the TurtleBot's
``eval.rollout=mujoco``).
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from enum import Enum
from typing import TYPE_CHECKING, Protocol

import numpy as np
import torch
from omegaconf import DictConfig

from circle_agent.common.options import ConfigError, Option, OptionGroup, require

if TYPE_CHECKING:  # torchrl is imported by the rollout: the config loads without it
    from tensordict import TensorDictBase
    from tensordict.nn import TensorDictModuleBase
    from torchrl.envs import EnvBase


class TaskMetrics(Protocol):
    """What a task's metrics of one rollout offer."""

    SUCCESS: str

    @property
    def success(self) -> bool: ...

    @property
    def score(self) -> float: ...

    def label(self) -> str: ...

    def as_dict(self) -> dict[str, float | int | bool]: ...


@dataclass(frozen=True)
class Evaluation:
    """One greedy rollout: its return, the task's metrics and the path it took.

    ``trajectory`` holds positions ``[T, 2]`` (the TurtleBot) or maze states ``[T]``.
    """

    episode_return: float
    metrics: TaskMetrics
    trajectory: np.ndarray
    headings: np.ndarray | None = None
    """(cos, sin) of the heading per step, for rendering (the TurtleBot only)."""
    goals: np.ndarray | None = None
    """The goal commanded at each step after the start (the TurtleBot's circles ``[T - 1, 3]``)."""

    @property
    def success(self) -> bool:
        return self.metrics.success

    def as_dict(self) -> dict[str, float | int | bool]:
        """Flat metrics, JSON-ready: ``return`` plus the task's metrics."""
        return {"return": self.episode_return, **self.metrics.as_dict()}


def greedy_rollout(policy: TensorDictModuleBase, env: EnvBase, steps: int) -> TensorDictBase:
    """One greedy episode of ``policy`` in the TorchRL ``env``, ``steps`` at most, ``[T]``."""
    from torchrl.envs import ExplorationType, set_exploration_type

    with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
        rollout = env.rollout(steps, policy, break_when_any_done=True)
    return rollout.reshape(-1)  # one episode; batched envs give [1, T]


# ---------------------------------------------------------------- the eval group


VIDEO_MIN_SIZE, VIDEO_MAX_SIZE = 64, 1920
"""Video frame sizes, pixels; MuJoCo renders up to ``offwidth`` x ``offheight`` of the
MJCF's ``<visual><global>`` (1920 x 1920 in ``tasks/turtlebot/turtlebot.xml``)."""


class EvalRollout(Enum):
    """How greedy evaluations are stepped (the TurtleBot's ``Evaluator``)."""

    mujoco = "mujoco"
    torchrl = "torchrl"


@dataclass
class GoalSwitch:
    """``eval.goal_switch``: from step ``step`` on, command the circle of ``radius``
    about ``center`` (the TurtleBot with ``eval.rollout=mujoco``)."""

    step: int = 1000
    radius: float = 1.5
    center: list[float] = field(default_factory=lambda: [0.0, 0.0])


@dataclass
class EvalConfig:
    """Greedy evaluation rollouts and what counts as ``circling``."""

    interval: int = 5_000
    steps: int = 2_000
    rollout: EvalRollout = EvalRollout.mujoco
    window_start: int = 500
    circling_max_radius_error: float = 0.25
    circling_min_laps: float = 1.0
    precise_max_radius_error: float = 0.02
    """A *precise* circle: circling, with a mean ``|r - R|`` of at most this (m); the
    studies' ``frames_to_precise``."""
    video: bool = False
    video_every: int = 10
    video_width: int = 480
    video_height: int = 480
    goal_switch: GoalSwitch | None = None
    overlap_frames: int | None = 2_560
    """Evaluate in a forked copy of the run while training goes on, and take the result
    in this many frames later (``run/forked_evaluation.py``); null: between batches."""


def _check_eval(ev: DictConfig) -> None:
    require(ev.interval > 0, "eval.interval", "> 0", ev.interval)
    require(ev.steps >= 1, "eval.steps", ">= 1", ev.steps)
    require(ev.window_start >= 0, "eval.window_start", ">= 0", ev.window_start)
    if ev.window_start >= ev.steps and ev.window_start == EvalConfig.window_start:
        # A shorter evaluation with the default window: the steps are what was changed.
        require(False, "eval.steps", f"> eval.window_start = {ev.window_start}, the step "
                "the metrics start at (lower eval.window_start too)", ev.steps)
    require(
        ev.window_start < ev.steps,
        "eval.window_start",
        f"< eval.steps = {ev.steps}",
        ev.window_start,
    )
    require(
        ev.circling_max_radius_error > 0,
        "eval.circling_max_radius_error",
        "> 0",
        ev.circling_max_radius_error,
    )
    require(
        ev.precise_max_radius_error > 0,
        "eval.precise_max_radius_error",
        "> 0",
        ev.precise_max_radius_error,
    )
    require(ev.circling_min_laps >= 0, "eval.circling_min_laps", ">= 0", ev.circling_min_laps)
    require(ev.video_every >= 1, "eval.video_every", ">= 1", ev.video_every)
    if ev.overlap_frames is not None:
        require(ev.overlap_frames >= 1, "eval.overlap_frames", ">= 1 or null", ev.overlap_frames)
    for key in ("video_width", "video_height"):
        size = ev[key]
        require(
            VIDEO_MIN_SIZE <= size <= VIDEO_MAX_SIZE,
            f"eval.{key}",
            f">= {VIDEO_MIN_SIZE} and <= {VIDEO_MAX_SIZE} (the MJCF's offscreen buffer)",
            size,
        )
    if ev.video and os.environ.get("MUJOCO_GL", "") not in ("egl", "osmesa", "glfw"):
        raise ConfigError(
            "eval.video=true needs MUJOCO_GL=osmesa (or egl on a GPU) set before the run "
            f"starts (got MUJOCO_GL={os.environ.get('MUJOCO_GL', '')!r})"
        )
    switch = ev.get("goal_switch")
    if switch is not None:
        require(
            0 < switch.step < ev.steps,
            "eval.goal_switch.step",
            f"> 0 and < eval.steps = {ev.steps}",
            switch.step,
        )
        require(switch.radius > 0, "eval.goal_switch.radius", "> 0", switch.radius)
        require(len(switch.center) == 2, "eval.goal_switch.center", "[cx, cy]", switch.center)
        require(
            ev.rollout.name == "mujoco",
            "eval.rollout",
            "mujoco with eval.goal_switch",
            ev.rollout.name,
        )


EVAL = OptionGroup("eval", {"eval": Option(EvalConfig, check=_check_eval)}, tag=None)
