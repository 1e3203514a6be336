"""The root config of ``python -m circle_agent.noise`` (``conf/noise.yaml``)."""

from __future__ import annotations

from dataclasses import dataclass, field

from hydra.core.config_store import ConfigStore
from omegaconf import MISSING

from circle_agent.run.loggers import LoggerConfig


@dataclass
class NoiseAntsConfig:
    """Noise as velocity: ants turning to ``2 pi * noise(x, y, t)``."""

    count: int = 200
    steps: int = 300
    frequency: float = 0.25
    step_size: float = 0.05
    time_scale: float = 0.0
    gif: bool = True


@dataclass
class NoiseConfig:
    """The root config of ``python -m circle_agent.noise`` (``conf/noise.yaml``)."""

    seed: int = 0
    octaves: int = 1
    ants: NoiseAntsConfig = field(default_factory=NoiseAntsConfig)
    logger: LoggerConfig = MISSING


def register() -> None:
    """Store the root schema as ``noise_schema`` (the logger group is the training's;
    ``run/config.py`` calls this with the other registrations)."""
    ConfigStore.instance().store(name="noise_schema", node=NoiseConfig)
