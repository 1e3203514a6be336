"""Metric loggers: torchrl ``WandbLogger`` (always offline), ``CSVLogger`` or none.

The ``logger`` config group (schemas, builders) is :data:`LOGGERS`. torchrl's
loggers (and wandb) are imported when one is built, so that the config loads
without them.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from omegaconf import MISSING, DictConfig

from circle_agent.common.options import Option, OptionGroup
from circle_agent.common.scalars import SCALARS_CSV, append_scalars

if TYPE_CHECKING:
    from torchrl.record.loggers import CSVLogger, Logger, WandbLogger


@dataclass
class LoggerConfig:
    """Base of the ``logger`` group (``none`` logs nothing)."""

    kind: str = MISSING


@dataclass
class WandbLoggerConfig(LoggerConfig):
    """torchrl ``WandbLogger``, always offline; the run folder is in the run dir."""

    kind: str = "wandb"
    project: str = "circle_agent"
    group: str | None = None


def _wandb(logger: DictConfig, run_dir: Path, run_name: str, run_id, config) -> WandbLogger:
    os.environ["WANDB_MODE"] = "offline"
    os.environ.setdefault("WANDB_SILENT", "true")
    import wandb
    from torchrl.record.loggers import WandbLogger

    from circle_agent.run.workarounds import wandb_launch_inputs_read_only_when_staged

    wandb_launch_inputs_read_only_when_staged()
    return WandbLogger(
        exp_name=run_name,
        offline=True,
        save_dir=str(run_dir),
        project=logger.project,
        group=logger.group,
        id=run_id,
        config=config,
        mode="offline",
        settings=wandb.Settings(console="off", x_disable_stats=True),
        log_env_packages=False,
    )


def _csv(logger: DictConfig, run_dir: Path, *_) -> CSVLogger:
    from torchrl.record.loggers import CSVLogger

    return CSVLogger(exp_name="csv", log_dir=str(run_dir))


LOGGERS = OptionGroup(
    "logger",
    {
        "wandb": Option(WandbLoggerConfig, _wandb),
        "csv": Option(LoggerConfig, _csv),
        "none": Option(LoggerConfig, lambda *_: None),
    },
)


def make_logger(
    logger: DictConfig,
    run_dir: Path,
    run_name: str,
    run_id: str | None = None,
    config: dict[str, Any] | None = None,
) -> Logger | None:
    """The configured logger writing inside ``run_dir``; ``None`` for ``logger=none``.

    wandb runs offline: ``WANDB_MODE=offline`` is set before ``wandb.init``,
    so it never asks for an account or opens a connection. ``config``, the
    resolved config as plain data, is passed at init (offline runs drop later
    config updates). ``run_id`` continues that wandb run (``resume="allow"``):
    a resumed training writes a new offline folder with the same id, and
    ``wandb sync`` of both folders gives one run.
    """
    return LOGGERS.build(logger, run_dir, run_name, run_id, config)


def log_scalars(logger: Logger | None, run_dir: Path, step: int, metrics: dict[str, float]) -> None:
    """``metrics`` at ``step`` to the logger (if any) and to the run dir's ``scalars.csv``."""
    if logger is not None:
        logger.log_metrics(metrics, step=step)
    append_scalars(run_dir / SCALARS_CSV, step, metrics)


def _is_wandb(logger: Logger | None) -> bool:
    if logger is None:
        return False
    from torchrl.record.loggers import WandbLogger

    return isinstance(logger, WandbLogger)


def log_images(logger: Logger | None, images: dict[str, Path], step: int | None = None) -> None:
    """Log PNG files as images (wandb); other loggers keep them as files in the run dir."""
    if _is_wandb(logger):
        import wandb

        payload = {name: wandb.Image(str(path)) for name, path in images.items()}
        logger.experiment.log(_with_step(payload, step))


def run_id(logger: Logger | None) -> str | None:
    """The wandb run id (to continue the same run after a resume), else ``None``."""
    return logger.experiment.id if _is_wandb(logger) else None


def log_video(logger: Logger | None, name: str, path: Path, step: int | None = None) -> None:
    """Log a GIF/MP4 file as a wandb video (other loggers keep the file in the run dir)."""
    if _is_wandb(logger):
        import wandb

        logger.experiment.log(_with_step({name: wandb.Video(str(path))}, step))


def _with_step(payload: dict, step: int | None) -> dict:
    """Media carry the frame count as a ``media/step`` value, not as wandb's global
    step, which torchrl's WandbLogger leaves to wandb (its scalars have step keys)."""
    return payload if step is None else {**payload, "media/step": step}


def close_logger(logger: Logger | None) -> None:
    """Finish the wandb run (so the next job of a multirun starts its own)."""
    if _is_wandb(logger):
        logger.experiment.finish()
