"""The root config of ``python -m circle_agent.maze`` (``conf/maze.yaml``)."""

from __future__ import annotations

from dataclasses import dataclass, field

from hydra.core.config_store import ConfigStore
from omegaconf import MISSING

from circle_agent.run.loggers import LoggerConfig


@dataclass
class MazeConfig:
    """A maze layout (``1d`` or ``2d``) and its targets ``[[x, y], ...]``."""

    layout: str = "1d"
    targets: list[list[int]] = field(default_factory=lambda: [[5, 0]])


@dataclass
class MazeAppConfig:
    """The root config of ``python -m circle_agent.maze`` (``conf/maze.yaml``)."""

    maze: MazeConfig = MISSING
    iterations: int = 1000
    gamma: float = 0.9
    seed: int = 0
    logger: LoggerConfig = MISSING


def register() -> None:
    """Store the root schema as ``maze_schema`` and ``schema/maze/maze``
    (the app's ``__main__`` calls this before Hydra composes)."""
    store = ConfigStore.instance()
    store.store(name="maze_schema", node=MazeAppConfig)
    store.store(group="schema/maze", name="maze", node=MazeConfig)
