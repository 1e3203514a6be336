"""The circle task behind Gymnasium's interface, for SB3, CleanRL or torchrl's ``GymEnv``.

    import gymnasium as gym
    env = gym.make("circle_agent.gym_env:circle_agent/TurtleBotCircle-v0", discrete=True)

(the ``module:`` prefix makes Gymnasium import this module, which registers
the id; after ``import circle_agent.gym_env`` the bare id works). Keyword arguments are
those of :func:`circle_agent.envs.turtlebot.load` plus ``discrete`` (21
actions on the omega grid, or the continuous omega), ``n_actions``, ``obs``
(``xy`` or ``xy_heading``) and ``position_scale`` (the observation holds
``x / position_scale``, as the DQN policy sees it).
"""

from __future__ import annotations

from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces

from circle_agent.envs import turtlebot
from circle_agent.envs.transforms import OBSERVATION_KEYS, omega_grid

ENV_ID = "circle_agent/TurtleBotCircle-v0"


class TurtleBotCircleEnv(gymnasium.Env):
    """The dm_control task (``turtlebot.load``) as a ``gymnasium.Env``."""

    metadata = {"render_modes": []}

    def __init__(
        self,
        discrete: bool = True,
        n_actions: int = 21,
        obs: str = "xy_heading",
        position_scale: float = turtlebot.DEFAULT_RADIUS,
        max_steps: int = turtlebot.DEFAULT_MAX_STEPS,
        **task_kwargs: Any,
    ):
        if obs not in OBSERVATION_KEYS:
            raise ValueError(f"obs must be one of {sorted(OBSERVATION_KEYS)} (got {obs!r})")
        self._env = turtlebot.load(max_steps=max_steps, **task_kwargs)
        low, high = self._env.task.omega_range
        self._grid = omega_grid(low, high, n_actions).numpy() if discrete else None
        self.action_space = (
            spaces.Discrete(n_actions)
            if discrete
            else spaces.Box(low, high, shape=(1,), dtype=np.float64)
        )
        self._keys = OBSERVATION_KEYS[obs]
        self._scale = float(position_scale)
        # Positions stay within the arena but for the step that leaves it.
        reach = 2 * self._env.task.arena_half_width / self._scale
        bound = np.array([reach, reach, 1.0, 1.0][: 2 * len(self._keys)])
        self.observation_space = spaces.Box(-bound, bound, dtype=np.float64)

    def _observation(self, timestep) -> np.ndarray:
        parts = [timestep.observation[key] for key in self._keys]
        parts[0] = parts[0] / self._scale
        return np.concatenate(parts).astype(np.float64)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        if seed is not None:
            self._env.task._random = np.random.RandomState(seed)
        timestep = self._env.reset()
        return self._observation(timestep), {"position": timestep.observation["position"]}

    def step(self, action):
        if self._grid is not None:
            omega = np.array([self._grid[int(action)]])
        else:
            omega = np.asarray(action, dtype=np.float64).reshape(1)
        timestep = self._env.step(omega)
        terminated = timestep.last() and timestep.discount == 0.0
        truncated = timestep.last() and not terminated
        info = {"position": timestep.observation["position"]}
        return self._observation(timestep), float(timestep.reward), terminated, truncated, info

    @property
    def physics(self) -> turtlebot.Physics:
        return self._env.physics


def register() -> None:
    """Register ``circle_agent/TurtleBotCircle-v0`` with Gymnasium (done on import)."""
    if ENV_ID not in gymnasium.registry:
        gymnasium.register(id=ENV_ID, entry_point="circle_agent.gym_env:TurtleBotCircleEnv")


register()
