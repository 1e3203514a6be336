"""TurtleBot circle domain: the dm_control task on the model of ``model.py``.

The robot drives at a constant linear speed; the action is the commanded
angular velocity omega (rad/s). The task turns (v, omega) into wheel speeds
with the differential-drive model, so MuJoCo's contact physics, not a
kinematic shortcut, moves the robot. Episodes start at the origin and end
(discount 0) when the robot leaves the square workspace; the time limit
truncates them (discount 1).

Written in the shape of ``dm_control/suite/point_mass.py``: a ``Physics``
subclass with named read-outs (``model.py``), a task, and ``load()``.
:class:`MultiRobotCircleTask` drives ``num_robots`` copies of the robot with one action
per robot; the single-robot :class:`CircleTask` is the reference, which ``make_env`` adapts
to TorchRL with transforms (``task.py``), and ``robots.py`` steps the multi-robot task for
the batched env, the greedy rollout and the Gymnasium face.
"""

from __future__ import annotations

import collections
import math

import numpy as np
from dm_control.rl import control
from dm_env import specs

from circle_agent.tasks.turtlebot.goals import GOAL_KEY, CircleGoals
from circle_agent.tasks.turtlebot.model import (
    DEFAULT_ARENA_HALF_WIDTH,
    DEFAULT_CONTROL_TIMESTEP,
    DEFAULT_LINEAR_SPEED,
    DEFAULT_MAX_STEPS,
    DEFAULT_OMEGA_RANGE,
    DEFAULT_PHYSICS_TIMESTEP,
    DEFAULT_RADIUS,
    WHEEL_RADIUS,
    WHEEL_SEPARATION,
    Physics,
    make_physics,
    wheel_speeds,
)
from circle_agent.tasks.turtlebot.rewards import CircleReward, TangentialReward, state_reward

__all__ = [
    "DEFAULT_ARENA_HALF_WIDTH",
    "DEFAULT_CONTROL_TIMESTEP",
    "DEFAULT_LINEAR_SPEED",
    "DEFAULT_MAX_STEPS",
    "DEFAULT_OMEGA_RANGE",
    "DEFAULT_PHYSICS_TIMESTEP",
    "DEFAULT_RADIUS",
    "WHEEL_RADIUS",
    "WHEEL_SEPARATION",
    "CircleTask",
    "MultiRobotCircleTask",
    "Physics",
    "default_reward",
    "load",
    "make_physics",
    "wheel_speeds",
]


def default_reward(radius: float = DEFAULT_RADIUS) -> CircleReward:
    """The task's own reward, the project's default (``reward=tangential``)."""
    return TangentialReward(radius=radius, cap=10.0)


def load(
    linear_speed: float = DEFAULT_LINEAR_SPEED,
    radius: float = DEFAULT_RADIUS,
    arena_half_width: float = DEFAULT_ARENA_HALF_WIDTH,
    omega_range: tuple[float, float] = DEFAULT_OMEGA_RANGE,
    control_timestep: float = DEFAULT_CONTROL_TIMESTEP,
    physics_timestep: float = DEFAULT_PHYSICS_TIMESTEP,
    max_steps: int | None = DEFAULT_MAX_STEPS,
    random_heading: bool = False,
    start_radius: float = 0.0,
    reward: CircleReward | None = None,
    random: int | np.random.RandomState | None = None,
    goals: CircleGoals | None = None,
) -> control.Environment:
    """Build the (single-robot) circle-driving environment.

    Args:
        linear_speed: constant forward speed v (m/s). With the defaults the
            target circle needs omega = v / R = 0.1 rad/s.
        radius: radius R of the target circle around the origin (m).
        arena_half_width: the episode terminates when |x| or |y| exceeds it (m).
        omega_range: bounds of the commanded angular velocity (rad/s).
        control_timestep: seconds between actions.
        physics_timestep: MuJoCo integration step; the number of substeps per
            action is ``control_timestep / physics_timestep``.
        max_steps: control steps before the episode is truncated; ``None`` for
            no limit (e.g. when a TorchRL ``StepCounter`` truncates instead).
        random_heading: start each episode with a uniformly random heading
            instead of heading 0 (along +x).
        start_radius: start each episode at a uniformly random point of the
            disc of this radius around the origin (0: at the origin).
        reward: the task's reward; defaults to :func:`default_reward`.
        random: seed or ``RandomState`` for the initial state.
        goals: the commanded circles (``goals.py``); default: ``radius`` about the origin.
    """
    physics = make_physics(radius, 1, physics_timestep)
    task = CircleTask(
        linear_speed=linear_speed,
        radius=radius,
        arena_half_width=arena_half_width,
        omega_range=omega_range,
        random_heading=random_heading,
        start_radius=start_radius,
        reward=reward,
        random=random,
        goals=goals,
    )
    n_sub_steps = control.compute_n_steps(control_timestep, physics_timestep)
    # Half a step short of the limit, so that the float division in
    # dm_control's step limit cannot add an extra step.
    time_limit = (
        float("inf") if max_steps is None else (max_steps - 0.5) * n_sub_steps * physics_timestep
    )
    return control.Environment(physics, task, time_limit=time_limit, n_sub_steps=n_sub_steps)


class MultiRobotCircleTask(control.Task):
    """Drive ``num_robots`` robots at constant speed; the action is one omega per robot.

    A ``control.Task`` with the ``random`` state that the suite's ``base.Task`` adds
    (seeded from ``random``: a seed or a ``RandomState``), and none of that class's reward
    colouring, which this model has no materials for. It does not subclass ``base.Task``:
    importing it runs ``dm_control.suite``'s package init, which imports all of the
    suite's domains (SciPy with one of them), a cost of every run's start-up
    (BENCHMARKS.md, issue 37).

    Observations, rewards and the "outside the workspace" test have one row
    per robot. :meth:`reset_robots` restarts any subset at the origin, which is
    how the batched TorchRL environment resets each robot independently.
    ``goals[n]`` is robot ``n``'s commanded circle ``[radius, cx, cy]``
    (float32), drawn again at each of its episode starts by ``goals``; the
    reward is measured about it and it is observed as ``goal``.
    """

    def __init__(
        self,
        num_robots: int = 1,
        linear_speed: float = DEFAULT_LINEAR_SPEED,
        radius: float = DEFAULT_RADIUS,
        arena_half_width: float = DEFAULT_ARENA_HALF_WIDTH,
        omega_range: tuple[float, float] = DEFAULT_OMEGA_RANGE,
        random_heading: bool = False,
        start_radius: float = 0.0,
        reward: CircleReward | None = None,
        random: int | np.random.RandomState | None = None,
        goals: CircleGoals | None = None,
    ) -> None:
        self.num_robots = int(num_robots)
        self.linear_speed = float(linear_speed)
        self.radius = float(radius)
        self.arena_half_width = float(arena_half_width)
        self.omega_range = (float(omega_range[0]), float(omega_range[1]))
        self.random_heading = random_heading
        self.start_radius = float(start_radius)
        self.reward = reward if reward is not None else default_reward(radius)
        self.goal_source = goals if goals is not None else CircleGoals(self.radius)
        self.goals = np.tile(self.goal_source.goal, (self.num_robots, 1))
        self.speed_scale: np.ndarray | None = None
        """Each robot's factor on ``linear_speed`` (``env.randomize.speed_error``); ``None``: 1."""
        if not isinstance(random, np.random.RandomState):
            random = np.random.RandomState(random)
        self._random = random

    @property
    def random(self) -> np.random.RandomState:
        """The task's random state: the start states and the goals it draws."""
        return self._random

    def action_spec(self, physics: Physics) -> specs.BoundedArray:
        """One continuous action per robot: omega in ``omega_range`` (rad/s)."""
        low, high = self.omega_range
        return specs.BoundedArray(
            shape=(self.num_robots,), dtype=np.float64, minimum=low, maximum=high, name="omega"
        )

    def reset_robots(self, physics: Physics, robots: np.ndarray) -> None:
        """Restart ``robots`` (indices): at the origin, or uniformly in the disc of
        ``start_radius``; facing +x, or a uniformly random heading; then their goals
        (random goals draw after the start states: a fixed goal leaves that stream as it was)."""
        count = len(robots)
        positions = np.zeros((count, 2))
        if self.start_radius > 0:
            # Uniform over the disc: radius R sqrt(u), angle uniform.
            radius = self.start_radius * np.sqrt(self.random.uniform(size=count))
            angle = self.random.uniform(-math.pi, math.pi, size=count)
            positions = np.stack([radius * np.cos(angle), radius * np.sin(angle)], axis=-1)
        if self.random_heading:
            headings = self.random.uniform(-math.pi, math.pi, size=count)
        else:
            headings = np.zeros(count)
        physics.place_robots(robots, positions, headings, self.linear_speed)
        self.goals[robots] = self.goal_source.draw(count, self.random)

    def initialize_episode(self, physics: Physics) -> None:
        self.reset_robots(physics, np.arange(self.num_robots))

    def before_step(self, action, physics: Physics) -> None:
        low, high = self.omega_range
        omega = np.clip(np.asarray(action, dtype=np.float64).reshape(self.num_robots), low, high)
        speed = self.linear_speed
        if self.speed_scale is not None:
            speed = speed * self.speed_scale
        physics.set_wheel_speeds(*wheel_speeds(speed, omega))

    def get_observation(self, physics: Physics) -> collections.OrderedDict:
        headings = physics.robot_headings()
        obs = collections.OrderedDict()
        obs["position"] = physics.robot_positions().copy()
        obs["heading"] = np.column_stack((np.cos(headings), np.sin(headings)))
        obs["velocity"] = physics.robot_velocities().copy()
        obs[GOAL_KEY] = self.goals.copy()
        return obs

    def get_reward(self, physics: Physics) -> np.ndarray:
        """Each robot's reward, of its float32 state about its goal
        (:func:`~.rewards.state_reward`)."""
        return state_reward(
            self.reward, physics.robot_positions(), physics.robot_velocities(), self.goals
        )

    def outside(self, physics: Physics) -> np.ndarray:
        """Which robots are outside the workspace, ``[N]`` bool."""
        return (np.abs(physics.robot_positions()) > self.arena_half_width).any(axis=-1)

    def get_termination(self, physics: Physics) -> float | None:
        """0.0 (terminal) once every robot is outside the workspace."""
        return 0.0 if self.outside(physics).all() else None


class CircleTask(MultiRobotCircleTask):
    """The single-robot task: observations of robot 0, a float reward."""

    def __init__(self, **kwargs) -> None:
        super().__init__(num_robots=1, **kwargs)

    def get_observation(self, physics: Physics) -> collections.OrderedDict:
        return collections.OrderedDict(
            (key, value[0]) for key, value in super().get_observation(physics).items()
        )

    def get_reward(self, physics: Physics) -> float:
        # A float32 value, exact in dm_control's float64 reward (DoubleToFloat gives it back).
        return float(super().get_reward(physics)[0])
