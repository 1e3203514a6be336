"""The ``env=maze`` schema and its checks (``tasks/maze/task.py`` builds the task)."""

from __future__ import annotations

from dataclasses import dataclass, field

from omegaconf import DictConfig

from circle_agent.common.options import ConfigError
from circle_agent.tasks.base import EnvConfig, check_episodes
from circle_agent.tasks.maze.layouts import make_layout


@dataclass
class MazeEnvConfig(EnvConfig):
    """A maze of the talk (``circle_agent/maze``), trained through the DQN pipeline."""

    name: str = "maze"
    layout: str = "1d"
    targets: list[list[int]] = field(default_factory=lambda: [[5, 0]])
    random_start: bool = True
    max_steps: int = 20
    num_robots: int = 8


def check_maze_env(env: DictConfig) -> None:
    try:
        make_layout(env.layout, env.targets)
    except ValueError as error:
        raise ConfigError(f"env.{str(error).removeprefix('maze.')}") from None
    check_episodes(env)
