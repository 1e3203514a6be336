"""Metric loggers: torchrl ``WandbLogger`` (always offline), ``CSVLogger`` or none, and
:class:`RunLog`, the hook that writes a run's scalars, images and video to one of them.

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
from circle_agent.run.hooks import Hook

if TYPE_CHECKING:
    from collections.abc import Callable

    from torchrl.record.loggers import CSVLogger, Logger, WandbLogger

    from circle_agent.run.checkpoint import RunCheckpoints
    from circle_agent.run.progress import RunState

LOG_INTERVAL_FRAMES = 1_000
"""Training scalars are averaged and logged about this often."""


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


class RunLog(Hook):
    """A run's scalars, images and video, to its logger and ``scalars.csv``.

    A line of the training scalars (their means since the last line, epsilon, counters,
    frames per second) every ``LOG_INTERVAL_FRAMES`` frames and at every evaluation,
    with the evaluation's scalars first (:meth:`evaluated`). While a forked evaluation
    is out (:meth:`hold`), lines are held; :meth:`release` writes them, the
    evaluation's scalars joined to the first, which is of the evaluation's frame. After
    a resume, frames up to the last logged step are collected again: their lines are not
    written twice (the last logged step is noted in the checkpoints folder).
    """

    def __init__(
        self,
        logger: Logger | None,
        run_dir: Path,
        folder: RunCheckpoints,
        state: RunState,
        epsilon: Callable[[], float],
    ) -> None:
        self.logger, self.run_dir, self.folder, self.state = logger, run_dir, folder, state
        self.epsilon = epsilon
        self.next = state.progress.frames + LOG_INTERVAL_FRAMES
        self._evaluated: dict[str, float] | None = None
        self._held: list[tuple[int, dict[str, float]]] | None = None

    def attach(self, logger: Logger | None) -> None:
        """Write to ``logger`` from now on; the run's progress keeps its wandb run id (a
        resumed run continues that wandb run)."""
        self.logger = logger
        self.state.progress.logger_run_id = run_id(logger)

    def evaluated(self, metrics: dict[str, float]) -> None:
        """This batch had an evaluation: its line is written now, ``metrics`` first."""
        self._evaluated = metrics

    def hold(self) -> None:
        """Hold the lines from now on (a forked evaluation is out)."""
        self._held = []

    def release(self, metrics: dict[str, float]) -> None:
        """Write the held lines, ``metrics`` (the evaluation's) joined to the first."""
        held, self._held = self._held or [], None
        if held:
            frames, first = held[0]
            held[0] = (frames, {**metrics, **first})
        for frames, line in held:
            self._write(frames, line)

    def after_batch(self, state: RunState) -> None:
        progress = state.progress
        if progress.frames < self.next and self._evaluated is None:
            return
        self.next = progress.frames + LOG_INTERVAL_FRAMES
        metrics, self._evaluated = self._evaluated or {}, None
        with state.times("logging"):
            elapsed = state.elapsed_s()
            metrics.update(state.stats.pop_means())
            metrics["train/epsilon"] = self.epsilon()
            metrics["train/updates"] = progress.updates
            metrics["train/episodes"] = progress.episodes
            metrics["time/fps"] = progress.frames / max(elapsed, 1e-9)
            metrics["time/elapsed_s"] = elapsed
            if self._held is not None:
                self._held.append((progress.frames, metrics))
            else:
                self._write(progress.frames, metrics)

    def _write(self, frames: int, metrics: dict[str, float]) -> None:
        progress = self.state.progress
        if frames > progress.last_logged_frames:
            log_scalars(self.logger, self.run_dir, frames, metrics)
            progress.last_logged_frames = frames
            self.folder.record_logged(frames)

    def images(self, images: dict[str, Path]) -> None:
        if images:
            log_images(self.logger, images, step=self.state.progress.frames)

    def video(self, name: str, path: Path) -> None:
        log_video(self.logger, name, path, self.state.progress.frames)

    def close(self) -> None:
        close_logger(self.logger)
