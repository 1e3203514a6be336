"""``Robots``: the one TurtleBot step path, on the MuJoCo physics directly.

Stepping (omega -> wheel speeds -> physics substeps), the robots' state read
out and the reward of that state are written here once. The batched TorchRL
env (``env.py``), the greedy evaluation rollout (``greedy_rollout.py``) and
the Gymnasium face (``gym_env.py``) drive their robots through it. The
single-robot dm_control ``Environment`` of :func:`~.domain.load` steps the same
task (``before_step``, ``n_sub_steps`` physics steps, ``after_step``, the
task's reward) on dm_control's side.
"""

from __future__ import annotations

import collections

import numpy as np
from dm_control.rl import control

from circle_agent.tasks.turtlebot.domain import (
    DEFAULT_CONTROL_TIMESTEP,
    DEFAULT_PHYSICS_TIMESTEP,
    DEFAULT_RADIUS,
    MultiRobotCircleTask,
    make_physics,
)
from circle_agent.tasks.turtlebot.rewards import state_reward


class Robots:
    """``num_robots`` TurtleBots in one MuJoCo model, stepped together."""

    def __init__(
        self,
        num_robots: int,
        radius: float = DEFAULT_RADIUS,
        control_timestep: float = DEFAULT_CONTROL_TIMESTEP,
        physics_timestep: float = DEFAULT_PHYSICS_TIMESTEP,
        **task_kwargs,
    ) -> None:
        """``task_kwargs``: those of :class:`~.domain.MultiRobotCircleTask` (speed, arena,
        omega range, start states, reward, ``random``), as :func:`~.domain.load` takes them."""
        self.num_robots = int(num_robots)
        self.physics = make_physics(radius, num_robots, physics_timestep)
        # As dm_control's Environment does: step with up-to-date positions.
        self.physics.legacy_step = True
        self.task = MultiRobotCircleTask(num_robots=num_robots, radius=radius, **task_kwargs)
        self.n_sub_steps = control.compute_n_steps(control_timestep, physics_timestep)
        self._all = np.arange(self.num_robots)

    def reset(self, robots: np.ndarray | None = None) -> None:
        """Restart all robots (a new episode of the model), or only those ``robots``
        (a bool mask or indices) in place."""
        if robots is None:
            with self.physics.reset_context():
                self.task.initialize_episode(self.physics)
            return
        robots = np.asarray(robots)
        self.task.reset_robots(self.physics, self._all[robots] if robots.dtype == bool else robots)
        self.physics.forward()

    def step(self, omega: np.ndarray | float) -> None:
        """One control step: each robot's commanded omega, then the physics substeps."""
        self.task.before_step(omega, self.physics)
        self.physics.step(self.n_sub_steps)
        self.task.after_step(self.physics)

    def observation(self) -> collections.OrderedDict:
        """``position [N, 2]``, ``heading [N, 2]`` (cos, sin), ``velocity [N, 3]`` (float64),
        ``goal [N, 3]`` (float32)."""
        return self.task.get_observation(self.physics)

    def reward(self) -> np.ndarray:
        """Each robot's reward of its current (float32) state, ``[N]``."""
        return self.task.get_reward(self.physics)

    def reward_of(
        self, positions: np.ndarray, velocities: np.ndarray, goals: np.ndarray
    ) -> np.ndarray:
        """The same reward of given states ``[T, 2]``, ``[T, 3]`` (float64: recorded, or
        the observation just read) about goals ``[T, 3]`` (or one ``[3]``), ``[T]``."""
        return state_reward(self.task.reward, positions, velocities, goals)

    @property
    def goals(self) -> np.ndarray:
        """Each robot's commanded circle ``[N, 3]`` (float32); assign rows to command another."""
        return self.task.goals

    def outside(self) -> np.ndarray:
        """Which robots have left the workspace, ``[N]`` bool."""
        return self.task.outside(self.physics)

    def seed(self, seed: int | None) -> None:
        """Seed the start states of the next resets."""
        self.task._random = np.random.RandomState(seed)
