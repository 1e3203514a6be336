"""The goal-conditioned circle task behind Gymnasium's goal interface, for HER libraries.

    import circle_agent, gymnasium as gym
    env = gym.make("circle_agent/TurtleBotGoal-v0")

The observation is the dict that SB3's ``HerReplayBuffer`` and other HER
libraries expect: ``observation`` (the position over ``position_scale`` and
the heading's cos and sin, about the origin), ``desired_goal`` (the commanded
circle ``[radius, cx, cy]``, drawn at each reset by ``goals``) and
``achieved_goal`` (the circle the robot is driving, its turning circle, where
training could command it, else the desired goal: the achieved goal of the
trainer's own hindsight buffer, :func:`~.goals.turning_circle`). Every step's
``info`` carries the robot's ``position`` and ``velocity`` (vx, vy, yaw rate):
:meth:`TurtleBotGoalEnv.compute_reward` pays, for any batch of steps and
desired goals, the training reward of each step's state about the desired
circle, so every reward the trainer takes, those of the motion too, is paid
as the env paid it. A HER library must hand it the infos (SB3:
``HerReplayBuffer(copy_info_dict=True)``).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch
from gymnasium import spaces

from circle_agent.tasks.gym_ids import register_ids
from circle_agent.tasks.turtlebot import domain
from circle_agent.tasks.turtlebot.goals import CircleGoals, turning_circle
from circle_agent.tasks.turtlebot.gym_env import TurtleBotCircleEnv
from circle_agent.tasks.turtlebot.rewards import CircleReward, SparseBandReward, state_reward

GOAL_ENV_ID = "circle_agent/TurtleBotGoal-v0"


class TurtleBotGoalEnv(TurtleBotCircleEnv):
    """One robot driving a commanded circle, with Gymnasium's goal-env observation.

    Keyword arguments are those of :class:`~.gym_env.TurtleBotCircleEnv`, and
    ``goals`` (default: radius in [1, 5] m, centres keeping the circle within
    9 m of the origin on each axis) and ``reward`` (default: ``sparse_band``).
    """

    def __init__(
        self,
        goals: CircleGoals | None = None,
        reward: CircleReward | None = None,
        **kwargs: Any,
    ):
        if goals is None:
            goals = CircleGoals(domain.DEFAULT_RADIUS, random=True)
        if reward is None:
            reward = SparseBandReward(radius=goals.radius)
        super().__init__(goals=goals, reward=reward, **kwargs)
        self._reward, self._goals = reward, goals
        # Drawn and achieved goals keep |c| + R within the draw's reach; the fixed one and
        # the evaluation's within the arena.
        reach = self._robots.task.arena_half_width
        goal_space = spaces.Box(
            np.array([0.0, -reach, -reach]), np.array([2 * reach, reach, reach]), dtype=np.float64
        )
        self.observation_space = spaces.Dict(
            {
                "observation": self.observation_space,
                "achieved_goal": goal_space,
                "desired_goal": goal_space,
            }
        )

    def _observe(self, *, reset: bool = False) -> tuple[dict[str, np.ndarray], dict]:
        observation, info = super()._observe(reset=reset)
        desired = torch.from_numpy(self._robots.observation()["goal"][0])
        achieved, _ = turning_circle(
            *(torch.from_numpy(info[key]).to(torch.float32) for key in ("position", "velocity")),
            desired,
            self._goals,
        )
        goals = {
            "observation": observation,
            "achieved_goal": achieved.numpy().astype(np.float64),
            "desired_goal": desired.numpy().astype(np.float64),
        }
        return goals, info

    def compute_reward(
        self, achieved_goal: np.ndarray, desired_goal: np.ndarray, info: Any
    ) -> np.ndarray:
        """The reward ``[...]`` of each step's state (its ``info``: one dict, or a list or
        array of them, one per row of ``desired_goal`` ``[..., 3]``) about the desired
        circle; the achieved goal is the circle that state drove."""
        infos = [info] if isinstance(info, dict) else list(np.asarray(info, dtype=object).ravel())
        if not infos or any(
            not isinstance(i, dict) or "position" not in i or "velocity" not in i for i in infos
        ):
            raise ValueError(
                "compute_reward: info must carry each step's 'position' and 'velocity' "
                "(SB3: HerReplayBuffer(copy_info_dict=True))"
            )
        desired = np.asarray(desired_goal, dtype=np.float32)
        shape = desired.shape[:-1]
        position = np.stack([i["position"] for i in infos]).reshape(*shape, 2)
        velocity = np.stack([i["velocity"] for i in infos]).reshape(*shape, 3)
        return state_reward(self._reward, position, velocity, desired).astype(np.float64)


register_ids()  # the ids of tasks/gym_ids.py, also for ``module:id`` without the package hook
