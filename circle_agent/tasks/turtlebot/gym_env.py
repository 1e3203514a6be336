"""The circle task behind Gymnasium's interface, for SB3, CleanRL or torchrl's ``GymEnv``.

    import gymnasium as gym
    env = gym.make(
        "circle_agent.tasks.turtlebot.gym_env:circle_agent/TurtleBotCircle-v0", discrete=True
    )

(``import circle_agent`` registers the bare id, see ``tasks/gym_ids.py``; the
``module:`` prefix still works). Keyword arguments are those of :func:`~.domain.load` plus
``discrete`` (21 actions on the omega grid, or the continuous omega),
``n_actions``, ``obs`` (``xy``, ``xy_heading``, ``xy_history`` or ``xy_displacement``),
``history`` (positions seen with ``xy_history``) and ``position_scale``.
The robot steps through the project's one step path (:class:`~.robots.Robots`),
is rewarded by the training reward and observed by the policy's observation
function (float32 values, here as float64).
"""

from __future__ import annotations

from typing import Any

import gymnasium
import numpy as np
import torch
from gymnasium import spaces

from circle_agent.tasks.gym_ids import register_ids
from circle_agent.tasks.turtlebot import domain
from circle_agent.tasks.turtlebot.actions import omega_grid
from circle_agent.tasks.turtlebot.observation import FrameHistory, PolicyObservation
from circle_agent.tasks.turtlebot.robots import Robots

ENV_ID = "circle_agent/TurtleBotCircle-v0"


class TurtleBotCircleEnv(gymnasium.Env):
    """One robot of the dm_control task as a ``gymnasium.Env``."""

    metadata = {"render_modes": []}

    def __init__(
        self,
        discrete: bool = True,
        n_actions: int = 21,
        obs: str = "xy_heading",
        position_scale: float = domain.DEFAULT_RADIUS,
        max_steps: int = domain.DEFAULT_MAX_STEPS,
        history: int = 4,
        **task_kwargs: Any,
    ):
        self._observation = PolicyObservation.of(
            obs,
            float(position_scale),
            history=history,
            linear_speed=task_kwargs.get("linear_speed", domain.DEFAULT_LINEAR_SPEED),
            control_timestep=task_kwargs.get("control_timestep", domain.DEFAULT_CONTROL_TIMESTEP),
        )
        history = self._observation.history
        self._history = FrameHistory(history, self._observation.finish)
        self._robots = Robots(1, **task_kwargs)
        self._max_steps, self._steps = max_steps, 0
        low, high = self._robots.task.omega_range
        self._grid = omega_grid(low, high, n_actions).numpy() if discrete else None
        self.action_space = (
            spaces.Discrete(n_actions)
            if discrete
            else spaces.Box(low, high, shape=(1,), dtype=np.float64)
        )
        # Positions stay within the arena but for the step that leaves it.
        bound = self._observation.bounds(self._robots.task.arena_half_width)
        self.observation_space = spaces.Box(-bound, bound, dtype=np.float64)

    def _observe(self, *, reset: bool = False) -> tuple[np.ndarray, dict]:
        state = self._robots.observation()
        frame = self._observation(
            {signal: torch.from_numpy(state[signal][0]) for signal in self._observation.signals}
        )
        seen = self._history.reset(frame) if reset else self._history.push(frame)
        info = {"position": state["position"][0], "velocity": state["velocity"][0]}
        return seen.numpy().astype(np.float64), info

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        if seed is not None:
            self._robots.seed(seed)
        self._robots.reset()
        self._steps = 0
        return self._observe(reset=True)

    def step(self, action):
        if self._grid is not None:
            omega = np.array([self._grid[int(action)]])
        else:
            omega = np.asarray(action, dtype=np.float64).reshape(1)
        self._robots.step(omega)
        self._steps += 1
        reward = float(self._robots.reward()[0])
        terminated = bool(self._robots.outside()[0])
        truncated = not terminated and self._steps >= self._max_steps
        observation, info = self._observe()
        return observation, reward, terminated, truncated, info

    @property
    def physics(self) -> domain.Physics:
        return self._robots.physics


register_ids()  # the ids of tasks/gym_ids.py, also for ``module:id`` without the package hook
