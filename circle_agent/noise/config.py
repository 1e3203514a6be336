"""The root config of ``python -m circle_agent.noise`` (``conf/noise.yaml``)."""

from __future__ import annotations

from dataclasses import dataclass, field

from hydra.core.config_store import ConfigStore
from omegaconf import MISSING, DictConfig

from circle_agent.common.options import require, require_finite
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


def check_noise(cfg: DictConfig) -> None:
    """The values the noise and the ants need; raises ``ConfigError`` naming the key."""
    require_finite("ants", cfg.ants)
    require(cfg.seed >= 0, "seed", ">= 0", cfg.seed)
    require(cfg.octaves >= 1, "octaves", ">= 1", cfg.octaves)
    for key in ("count", "steps"):
        require(cfg.ants[key] >= 1, f"ants.{key}", ">= 1", cfg.ants[key])
    for key in ("frequency", "step_size"):
        require(cfg.ants[key] > 0, f"ants.{key}", "> 0", cfg.ants[key])
    require(cfg.ants.time_scale >= 0, "ants.time_scale", ">= 0", cfg.ants.time_scale)


def register() -> None:
    """Store the root schema as ``noise_schema`` (the logger group is the training's;
    the app's ``__main__`` calls this before Hydra composes)."""
    ConfigStore.instance().store(name="noise_schema", node=NoiseConfig)
