"""The commanded circle: a goal ``[radius, cx, cy]`` per robot, and the ``goal`` config group.

``goal=fixed`` commands one circle (by default ``env.radius`` about the
origin, today's task); ``goal=random`` draws a circle for each robot at each
episode start: the radius uniform in ``[radius_min, radius_max]``, the centre
uniform where the whole circle stays ``margin`` metres inside the arena.
``goal.radius`` and ``goal.center`` are the circle the greedy evaluation
drives (with ``goal=random`` too); ``goal.held_out`` lists circles
``[R, cx, cy]`` never commanded as such in training, each driven once more at
the end of a run (``summary.json``: ``held_out``). ``goal.in_observation`` puts the goal in
the policy's observation (``observation.py``: position about the centre
scaled by the radius, and the radius); with ``goal=fixed`` it is off and
the observation is today's.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import torch
from omegaconf import DictConfig

from circle_agent.common.options import Option, OptionGroup, require

GOAL_KEY = "goal"
"""The key of each robot's commanded circle ``[radius, cx, cy]`` (float32) in the env's data."""
GOAL_SIZE = 3


@dataclass(frozen=True)
class CircleGoals:
    """Where an episode's commanded circle comes from: always ``(radius, center)``, or,
    with ``random``, a fresh draw at each robot's episode start."""

    radius: float
    center: tuple[float, float] = (0.0, 0.0)
    random: bool = False
    radius_range: tuple[float, float] = (1.0, 5.0)
    reach: float = 9.0
    """A drawn circle keeps ``|cx| + R`` and ``|cy| + R`` within this (m)."""
    excluded: tuple[tuple[float, float, float], ...] = ()
    """Circles ``(R, cx, cy)`` kept out of training: no drawn or relabelled goal lies within
    ``margin`` of one in each of R, cx and cy (the held-out goals)."""
    margin: float = 0.0

    @property
    def goal(self) -> np.ndarray:
        """The fixed goal ``[3]`` (float32)."""
        return np.array([self.radius, *self.center], dtype=np.float32)

    def evaluation(self) -> CircleGoals:
        """The fixed goal alone (what a greedy evaluation drives)."""
        return CircleGoals(self.radius, self.center)

    def switched(self, radius: float, center: tuple[float, float]) -> CircleGoals:
        """Another fixed goal with the same draw ranges."""
        return dataclasses.replace(self, radius=radius, center=tuple(center))

    def trained_on(self, circle: np.ndarray) -> bool:
        """Whether ``circle`` ``[3]`` lies in the range training draws from (margins about
        the held-out circles aside): the fixed goal alone, or with ``random`` a radius in
        ``radius_range`` and ``|cx| + R``, ``|cy| + R`` within ``reach``."""
        if not self.random:
            return bool(np.allclose(circle, self.goal))
        unbounded = dataclasses.replace(self, excluded=())
        return bool(unbounded.commandable(torch.as_tensor(circle, dtype=torch.float32)))

    def commandable(self, circle: torch.Tensor) -> torch.Tensor:
        """Whether training could command each circle ``[..., 3]``: its radius within
        ``radius_range``, ``|cx| + R`` and ``|cy| + R`` within ``reach``, and not within
        ``margin`` of an excluded circle. ``[...]`` bool."""
        radius = circle[..., 0]
        inside = (
            (radius >= self.radius_range[0])
            & (radius <= self.radius_range[1])
            & (circle[..., 1:].abs().amax(dim=-1) + radius <= self.reach)
        )
        for other in self.excluded:
            near = (circle - circle.new_tensor(other)).abs().amax(dim=-1) < self.margin
            inside &= ~near
        return inside

    def draw(self, count: int, random: np.random.RandomState) -> np.ndarray:
        """``count`` goals ``[count, 3]`` (float32): copies of the fixed one, or draws."""
        if not self.random:
            return np.tile(self.goal, (count, 1))
        goals = np.empty((count, GOAL_SIZE), dtype=np.float32)
        todo = np.arange(count)
        for _ in range(1000):  # redraw those near an excluded circle
            radius = random.uniform(*self.radius_range, size=len(todo))
            room = self.reach - radius
            centre = random.uniform(-1.0, 1.0, size=(len(todo), 2)) * room[:, None]
            goals[todo] = np.concatenate([radius[:, None], centre], axis=1)
            if not self.excluded:
                return goals
            todo = todo[~self.commandable(torch.from_numpy(goals[todo])).numpy()]
            if not len(todo):
                return goals
        raise ValueError("goal.held_out_margin: no circle left to draw outside the margins")


def turning_circle(
    position: torch.Tensor, velocity: torch.Tensor, goal: torch.Tensor, goals: CircleGoals
) -> tuple[torch.Tensor, torch.Tensor]:
    """The circle the robot is driving at a state, and whether training could command it.

    ``position`` ``[..., 2]`` and ``velocity`` ``[..., 3]`` (vx, vy, yaw rate) of the
    state. Moving at ``(vx, vy)`` and turning at ``omega``, the robot is on the circle
    of centre ``position + (-vy, vx) / omega`` and radius ``|v| / |omega|``, moving
    along it: relabelled with its own circle, a step is paid the full reward of every
    circle reward (distance 0, moving tangentially). Returns ``[..., 3]`` goals
    ``[radius, cx, cy]`` and a ``[...]`` bool: whether ``goals`` could command the
    circle (:meth:`CircleGoals.commandable`). Where it could not (driving straight,
    turning on the spot, a circle crossing the arena's edge or near a held-out one)
    the row is ``goal``'s, the commanded circle.
    """
    omega = velocity[..., 2]
    turning = omega != 0
    inverse = 1.0 / omega.where(turning, torch.ones_like(omega))
    left = torch.stack([-velocity[..., 1], velocity[..., 0]], dim=-1)
    centre = position + inverse.unsqueeze(-1) * left
    radius = velocity[..., :2].norm(dim=-1) * inverse.abs()
    circle = torch.cat([radius.unsqueeze(-1), centre], dim=-1)
    valid = turning & goals.commandable(circle)
    return circle.where(valid.unsqueeze(-1), goal.expand_as(circle)), valid


# ---------------------------------------------------------------- the goal group


@dataclass
class GoalConfig:
    """``goal=fixed`` or ``goal=random``: the commanded circle (TurtleBot only)."""

    kind: str = "fixed"
    radius: float | None = None
    """The fixed (and evaluation) circle's radius (m); ``null``: ``env.radius``."""
    center: list[float] = field(default_factory=lambda: [0.0, 0.0])
    radius_min: float = 1.0
    radius_max: float = 5.0
    margin: float = 1.0
    """Drawn circles stay this far inside the arena's edge (m)."""
    in_observation: bool = False
    held_out: list[Any] = field(default_factory=list)
    """Circles ``[R, cx, cy]`` evaluated once each at the end of training (lists of
    numbers: OmegaConf's nested ``float`` lists refuse an integer)."""
    held_out_margin: float | None = None
    """No drawn or relabelled goal lies within this of a held-out circle in each of R,
    cx and cy (m); ``null``: none kept out."""


def _check_goal(goal: DictConfig) -> None:
    require(len(goal.center) == 2, "goal.center", "[cx, cy]", list(goal.center))
    if goal.radius is not None:
        require(goal.radius > 0, "goal.radius", "> 0", goal.radius)
    require(
        0 < goal.radius_min <= goal.radius_max,
        "goal.radius_min",
        f"> 0 and <= goal.radius_max = {goal.radius_max}",
        goal.radius_min,
    )
    require(goal.margin >= 0, "goal.margin", ">= 0", goal.margin)
    if goal.get("held_out_margin") is not None:
        require(goal.held_out_margin >= 0, "goal.held_out_margin", ">= 0", goal.held_out_margin)
    for i, circle in enumerate(goal.held_out):
        numbers = isinstance(circle, Sequence) and all(
            isinstance(v, int | float) and not isinstance(v, bool) for v in circle
        )
        require(
            numbers and len(circle) == GOAL_SIZE and circle[0] > 0,
            f"goal.held_out[{i}]",
            "[R, cx, cy] with R > 0",
            list(circle),
        )


def held_out_goals(goal: DictConfig | None, arena_half_width: float) -> list[np.ndarray]:
    """The circles of ``goal.held_out`` ``[3]`` (float32), each inside the arena."""
    circles = [] if goal is None else [np.array(c, dtype=np.float32) for c in goal.held_out]
    for i, (radius, cx, cy) in enumerate(circles):
        require(
            max(abs(cx), abs(cy)) + radius < arena_half_width,
            f"goal.held_out[{i}]",
            f"a circle inside the arena (|c| + R < env.arena_half_width = {arena_half_width})",
            [float(v) for v in circles[i]],
        )
    return circles


GOALS = OptionGroup(
    "goal",
    {
        "fixed": Option(GoalConfig, check=_check_goal),
        "random": Option(GoalConfig, check=_check_goal),
    },
)
"""``goal=<option>``: the commanded circle; :func:`make_goals` builds it with the env's facts."""


def make_goals(goal: DictConfig | None, radius: float, arena_half_width: float) -> CircleGoals:
    """The goals of ``goal`` (``None``: today's fixed circle of ``radius`` about the origin)."""
    if goal is None:
        return CircleGoals(float(radius))
    fixed_radius = float(radius if goal.radius is None else goal.radius)
    reach = arena_half_width - goal.margin
    if goal.kind == "random":
        require(
            goal.radius_max < reach,
            "goal.radius_max",
            f"< env.arena_half_width - goal.margin = {reach}",
            goal.radius_max,
        )
    return CircleGoals(
        fixed_radius,
        (float(goal.center[0]), float(goal.center[1])),
        random=goal.kind == "random",
        radius_range=(float(goal.radius_min), float(goal.radius_max)),
        reach=float(reach),
        excluded=tuple(tuple(float(v) for v in circle) for circle in goal.held_out),
        margin=float(goal.get("held_out_margin") or 0.0),
    )
