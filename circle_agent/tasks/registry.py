"""The tasks' seam: the ``env`` config group (task name -> schema, task class, checks) and
the groups the tasks read besides it (``reward``, ``goal``).

``make_task(cfg)`` builds the task once; everything else asks it. Modules outside
``tasks/`` know the tasks only through this module and ``tasks/base.py``.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from typing import Any

from omegaconf import DictConfig

from circle_agent.common.options import ConfigError, Option, OptionGroup
from circle_agent.tasks.base import Task
from circle_agent.tasks.maze.config import MazeEnvConfig, check_maze_env
from circle_agent.tasks.turtlebot.config import TurtleBotEnvConfig, check_turtlebot_env
from circle_agent.tasks.turtlebot.goals import GOALS, GoalConfig
from circle_agent.tasks.turtlebot.rewards import REWARDS, RewardConfig

__all__ = [
    "GOALS",
    "REWARDS",
    "TASKS",
    "GoalConfig",
    "RewardConfig",
    "load_domain",
    "make_task",
]


TASK_GROUPS = ("reward", "goal")
"""The root config groups a task may read besides ``env`` and ``eval``."""


@dataclass(frozen=True)
class LazyTask:
    """A task class by its address, imported when first built or asked about.

    The schemas and checks of every task load without its simulator
    (dm_control, torchrl), so that ``--help`` and a config check stay fast.
    """

    module: str
    name: str
    reads: tuple[str, ...] = TASK_GROUPS
    """The root config groups besides ``env`` and ``eval`` the task is built from
    (:data:`TASK_GROUPS`); an override of any other is refused for it."""

    def load(self) -> type[Task]:
        return getattr(importlib.import_module(self.module), self.name)

    def __call__(self, *args: Any, **kwargs: Any) -> Task:
        return self.load()(*args, **kwargs)

    @property
    def renders_video(self) -> bool:
        return self.load().renders_video


TurtleBotTask = LazyTask("circle_agent.tasks.turtlebot.task", "TurtleBotTask")
MazeTask = LazyTask("circle_agent.tasks.maze.task", "MazeTask", reads=())



def refuse_unread_groups(env: DictConfig, overrides: list[str]) -> None:
    """Raise :class:`ConfigError` for an override (``reward=...``, ``goal.radius=...``)
    of a group that ``env``'s task is not built from, naming the override."""
    reads = TASKS.option(env).build.reads
    for override in overrides:
        key = override.lstrip("+~").partition("=")[0]
        group = key.partition(".")[0].partition("@")[0]
        if group in TASK_GROUPS and group not in reads:
            raise ConfigError(
                f"{override}: env {env.name} has no {group} option (it has its own); "
                f"leave {group} out"
            )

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


DM_CONTROL_DOMAINS = {"turtlebot": "circle_agent.tasks.turtlebot.domain"}
"""The tasks' dm_control domains, by name, each a module with ``load(**kwargs)``."""


def load_domain(name: str, **kwargs: Any):
    """The dm_control environment of domain ``name`` (as ``dm_control.suite.load`` gives
    a suite's), imported when asked; ``kwargs`` go to the domain's ``load``."""
    if name not in DM_CONTROL_DOMAINS:
        raise ValueError(f"no dm_control domain {name!r} (have: {sorted(DM_CONTROL_DOMAINS)})")
    return importlib.import_module(DM_CONTROL_DOMAINS[name]).load(**kwargs)
