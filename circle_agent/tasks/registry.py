"""The ``env`` config group: task name -> (schema, task class, checks).

``make_task(cfg)`` builds the task once; everything else asks it.
"""

from __future__ import annotations

from omegaconf import DictConfig

from circle_agent.common.options import Option, OptionGroup
from circle_agent.tasks.base import Task
from circle_agent.tasks.maze.task import MazeEnvConfig, MazeTask, check_maze_env
from circle_agent.tasks.turtlebot.config import TurtleBotEnvConfig, check_turtlebot_env
from circle_agent.tasks.turtlebot.task import TurtleBotTask

TASKS = OptionGroup(
    "env",
    {
        "turtlebot": Option(TurtleBotEnvConfig, TurtleBotTask, check_turtlebot_env),
        "maze": Option(MazeEnvConfig, MazeTask, check_maze_env),
    },
    tag="name",
)


def make_task(cfg: DictConfig) -> Task:
    """The task of ``cfg.env`` (with its reward, evaluation and goal groups)."""
    return TASKS.build(cfg.env, cfg.reward, cfg.eval, cfg.get("goal"))
