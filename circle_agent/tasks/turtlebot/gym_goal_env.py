"""The goal-conditioned circle task behind Gymnasium's goal interface, for HER libraries.

    import gymnasium as gym
    env = gym.make("circle_agent.tasks.turtlebot.gym_goal_env:circle_agent/TurtleBotGoal-v0")

The observation is the dict that SB3's ``HerReplayBuffer`` and other HER
libraries expect: ``observation`` (the position over ``position_scale`` and
the heading's cos and sin, about the origin), ``desired_goal`` (the commanded
circle ``[radius, cx, cy]``, drawn at each reset by ``goals``) and
``achieved_goal`` (the circle about the commanded centre through the robot's
position: ``[|p - c|, cx, cy]``). :meth:`TurtleBotGoalEnv.compute_reward`
pays, for any batch of achieved and desired goals, what the env paid: the
training reward of a state at the achieved distance from the desired circle.
Rewards that read the motion (``tangential``) cannot be recomputed from goals
alone and are refused.
"""

from __future__ import annotations

from typing import Any

import gymnasium
import numpy as np
import torch
from gymnasium import spaces

from circle_agent.tasks.turtlebot import domain
from circle_agent.tasks.turtlebot.goals import CircleGoals
from circle_agent.tasks.turtlebot.gym_env import TurtleBotCircleEnv
from circle_agent.tasks.turtlebot.rewards import (
    CircleReward,
    SparseBandReward,
    distance_from_origin,
)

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
        if reward.reads_motion:
            raise ValueError(
                f"reward: {type(reward).__name__} reads the motion; compute_reward cannot"
            )
        super().__init__(goals=goals, reward=reward, **kwargs)
        self._reward = reward
        reach = 2 * self._robots.task.arena_half_width
        goal_space = spaces.Box(
            np.array([0.0, -reach, -reach]), np.array([reach, reach, reach]), dtype=np.float64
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
        state = self._robots.observation()
        goal = torch.from_numpy(state["goal"][0])
        position = torch.from_numpy(state["position"][0]).to(torch.float32)
        # The distance the reward measures: of the float32 position, about the centre.
        distance = distance_from_origin(position - goal[1:]).reshape(1)
        achieved = torch.cat([distance, goal[1:]])
        goals = {
            "observation": observation,
            "achieved_goal": achieved.numpy().astype(np.float64),
            "desired_goal": goal.numpy().astype(np.float64),
        }
        return goals, info

    def compute_reward(
        self, achieved_goal: np.ndarray, desired_goal: np.ndarray, info: Any
    ) -> np.ndarray:
        """The reward ``[...]`` of reaching ``achieved_goal`` ``[..., 3]`` when
        ``desired_goal`` ``[..., 3]`` was commanded (centres taken as the desired ones)."""
        achieved = torch.as_tensor(np.asarray(achieved_goal), dtype=torch.float32)
        desired = torch.as_tensor(np.asarray(desired_goal), dtype=torch.float32)
        # A point at the achieved distance from the origin, about the desired circle
        # moved to the origin: the same float32 distance the env's reward measured.
        position = torch.stack([achieved[..., 0], torch.zeros_like(achieved[..., 0])], dim=-1)
        about_origin = torch.cat([desired[..., :1], torch.zeros_like(desired[..., 1:])], dim=-1)
        return self._reward(position, None, about_origin).numpy().astype(np.float64)


def register() -> None:
    """Register ``circle_agent/TurtleBotGoal-v0`` with Gymnasium (done on import)."""
    if GOAL_ENV_ID not in gymnasium.registry:
        gymnasium.register(
            id=GOAL_ENV_ID,
            entry_point="circle_agent.tasks.turtlebot.gym_goal_env:TurtleBotGoalEnv",
        )


register()
