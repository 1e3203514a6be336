"""Checkpoints of a run, written and read with ``torchrl.checkpoint``.

A checkpoint is one ``torchrl.checkpoint`` archive (a ZIP with a JSON
manifest, TensorDict tensor payloads, JSON values and CRC-32 checksums);
reading one never unpickles objects. A run dir's ``checkpoints/`` holds

* ``step-<frames>.pt`` every ``checkpoint.interval`` frames, on SIGINT/SIGTERM
  and at the end; the newest ``checkpoint.keep`` are kept;
* ``latest.pt`` after every evaluation and ``best.pt`` for the best one
  (success first, then the task's score), each beside the PNG of its
  evaluation.

Components: ``q_network`` (the greedy policy), ``loss`` (online and target
networks), ``target_updater`` (its counter), ``optimizer``, ``exploration``,
``progress`` (counters, evaluation history, logger run id), ``config`` (the
resolved config), ``rng`` (Python, NumPy and torch generators) and, with
``checkpoint.replay_buffer=true``, ``replay_buffer``.
"""

from __future__ import annotations

import logging
import os
import shutil
import zipfile
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from omegaconf import DictConfig

from circle_agent.common.options import Option, OptionGroup, require
from circle_agent.dqn.agent import Agent
from circle_agent.run.hooks import Hook
from circle_agent.run.progress import EvaluationHistory, Progress, next_multiple
from circle_agent.run.storage import StorageError, publish, write_text

if TYPE_CHECKING:  # torchrl is imported when a checkpoint is made or read
    from torchrl.checkpoint import Checkpoint

    from circle_agent.run.progress import RunState

log = logging.getLogger(__name__)

CHECKPOINT_DIR = "checkpoints"
LATEST = "latest.pt"
BEST = "best.pt"
STEP_PREFIX = "step-"
LOGGED = "last_logged_step"


def _read_errors() -> tuple[type[BaseException], ...]:
    """What reading a damaged or foreign checkpoint raises."""
    from torchrl.checkpoint import CheckpointError

    return (CheckpointError, OSError, ValueError, KeyError, RuntimeError, zipfile.BadZipFile)


class CheckpointLoadError(ValueError):
    """A checkpoint path that is missing, unreadable or not ours; names the path."""


@dataclass
class CheckpointConfig:
    """Periodic checkpoints for resuming (``checkpoints/step-<frames>.pt``)."""

    interval: int = 20_000
    keep: int = 3
    replay_buffer: bool = False


def _check_checkpoint(ck: DictConfig) -> None:
    require(ck.interval > 0, "checkpoint.interval", "> 0", ck.interval)
    require(ck.keep >= 1, "checkpoint.keep", ">= 1", ck.keep)


CHECKPOINTS = OptionGroup(
    "checkpoint", {"checkpoint": Option(CheckpointConfig, check=_check_checkpoint)}, tag=None
)


def training_checkpoint(
    agent: Agent,
    exploration: Any,
    progress: dict[str, Any],
    config: dict[str, Any],
    replay_buffer: Any | None = None,
) -> Checkpoint:
    """The set of components that make up a training checkpoint (``config``: the
    resolved config as plain data, ``run.config.to_container``)."""
    from torchrl.checkpoint import Checkpoint, GlobalRNGState

    components = dict(
        q_network=agent.q_network,
        loss=agent.loss,
        target_updater=agent.target_updater,
        optimizer=agent.optimizer,
        exploration=exploration,
        progress=progress,
        config=config,
        rng=GlobalRNGState(),
    )
    if agent.averaged is not None:  # optim.ema: the policy's moving average
        components[AVERAGED] = agent.averaged
    if replay_buffer is not None:
        components["replay_buffer"] = replay_buffer
    return Checkpoint(format="archive", **components)


class RunCheckpoints:
    """The ``checkpoints/`` folder of a run dir: atomic saves, rotation, fallback loads.

    A save goes to a temporary file in the same folder, is fsync'ed, then
    renamed over the target (and the folder fsync'ed), so a reader sees the
    old file or the new one, never half of one (``run/storage.py``); a save
    that fails raises :class:`~circle_agent.run.storage.StorageError` and
    leaves the previous checkpoints whole. torchrl's ``CheckpointRotation``
    does the rotation but renames without an fsync, which a power cut can
    turn into a truncated file under the final name.
    """

    def __init__(self, run_dir: Path, keep: int = 3):
        self.directory = Path(run_dir) / CHECKPOINT_DIR
        self.keep = keep

    def save(self, checkpoint: Checkpoint, name: str, frames: int) -> Path:
        return self._publish(
            name, lambda staging: checkpoint.save(staging, metadata={"frames": frames})
        )

    def keep_as(self, source: Path, name: str) -> Path:
        """``source`` (a file just saved) also under ``name``, atomically, written once.

        A hard link: ``latest.pt`` and ``best.pt`` of the same evaluation share
        one file until the next save replaces ``latest.pt`` with a new one.
        Where the filesystem has no hard links, the file is copied.
        """

        def link_or_copy(staging: Path) -> None:
            try:
                os.link(source, staging)
            except OSError:
                shutil.copyfile(source, staging)

        return self._publish(name, link_or_copy)

    def picture(self, name: str) -> Path:
        """The trajectory picture kept beside the checkpoint ``name``."""
        return self.directory / f"{Path(name).stem}_trajectory.png"

    def _publish(self, name: str, write: Callable[[Path], object]) -> Path:
        return publish(self.directory / name, write)

    def save_step(self, checkpoint: Checkpoint, frames: int) -> Path:
        """``step-<frames>.pt``, then drop all but the newest ``keep`` of them."""
        path = self.save(checkpoint, f"{STEP_PREFIX}{frames:010d}.pt", frames)
        for old in self.step_files()[self.keep :]:
            try:
                old.unlink(missing_ok=True)
            except OSError as error:
                raise StorageError(old, error) from error
        return path

    def record_logged(self, frames: int) -> None:
        """Note the last logged step outside the checkpoints (it survives ``kill -9``)."""
        write_text(self.directory / LOGGED, str(frames), durable=False)

    def last_logged(self) -> int:
        try:
            return int((self.directory / LOGGED).read_text())
        except (OSError, ValueError):
            return 0

    def step_files(self) -> list[Path]:
        """The periodic checkpoints, newest first."""
        return sorted(self.directory.glob(f"{STEP_PREFIX}*.pt"), reverse=True)

    def resume_candidates(self) -> list[Path]:
        """Checkpoints to resume from, newest first (periodic ones by their name)."""
        paths = [*self.step_files(), self.directory / LATEST]
        return sorted((p for p in paths if p.is_file()), key=_frames_of, reverse=True)

    def restore(
        self, checkpoint: Checkpoint, saved: dict[str, Any]
    ) -> tuple[Path, Progress, EvaluationHistory]:
        """Load the newest readable checkpoint into the run's components (all but its
        config); the file, and the progress and evaluation history it held (``saved``
        is the dict the checkpoint's ``progress`` component loads into)."""
        components = [name for name in checkpoint.components if name != "config"]
        path = self.load_newest(checkpoint, components)
        progress = Progress(**saved)
        progress.last_logged_frames = max(progress.last_logged_frames, self.last_logged())
        history = EvaluationHistory()
        history.load_state_dict(progress.history)
        return path, progress, history

    def load_newest(self, checkpoint: Checkpoint, components: list[str]) -> Path:
        """Load the newest checkpoint that reads cleanly; warn about each that does not."""
        for path in self.resume_candidates():
            try:
                checkpoint.load(path, components=components)
            except _read_errors() as error:
                log.warning("skipping unreadable checkpoint %s (%s)", path, error_reason(error))
                continue
            return path
        raise CheckpointLoadError(f"{self.directory}: no readable checkpoint to resume from")


class CheckpointHook(Hook):
    """A run's checkpoints as a hook of its loop: ``step-<frames>.pt`` every
    ``checkpoint.interval`` frames (none at the budget's end, whose checkpoint the loop
    writes), and ``latest.pt``/``best.pt`` with their pictures for each evaluation.

    ``checkpoint`` holds the run's components; ``state.sync()`` brings its progress up to
    date before every save. ``frames``: the run's frames when it starts (or resumes).
    """

    def __init__(
        self, folder: RunCheckpoints, checkpoint: Checkpoint, interval: int, frames: int = 0
    ) -> None:
        self.folder, self.checkpoint = folder, checkpoint
        self.interval = interval
        self.next = next_multiple(frames, interval)

    def due(self, state: RunState) -> bool:
        """Whether a step checkpoint is due at this batch."""
        return state.progress.frames >= self.next and not state.final

    def claim(self, state: RunState) -> bool:
        """Whether a step checkpoint is due at this batch; if so, the caller writes it
        (a forked evaluation does, for its frame) and this hook will not."""
        due = self.due(state)
        if due:
            self.next = next_multiple(state.progress.frames, self.interval)
        return due

    def after_batch(self, state: RunState) -> None:
        if self.claim(state):
            with state.times("checkpoints"):
                self.save_step(state)

    def save_step(self, state: RunState) -> Path:
        """``step-<frames>.pt`` of the run as it stands."""
        state.sync()
        return self.folder.save_step(self.checkpoint, state.progress.frames)

    def save_evaluated(
        self, state: RunState, is_best: bool, draw: Callable[[Path], object]
    ) -> None:
        """``latest.pt`` and its picture (``draw(path)``), both also as ``best.pt``'s if the
        evaluation just counted is the best so far."""
        folder = self.folder
        state.sync()
        picture = folder.picture(LATEST)
        with state.times("checkpoints"):
            latest = folder.save(self.checkpoint, LATEST, state.progress.frames)
        with state.times("figures"):
            draw(picture)
        if is_best:
            folder.keep_as(latest, BEST)
            shutil.copyfile(picture, folder.picture(BEST))


def _frames_of(path: Path) -> int:
    """Frames of a checkpoint: from a ``step-<frames>.pt`` name, else from its manifest.

    Names are trusted over contents, so a damaged newest file is still tried
    first -- and reported -- before an older one is used.
    """
    if path.name.startswith(STEP_PREFIX):
        return int(path.stem.removeprefix(STEP_PREFIX))
    try:
        from torchrl.checkpoint import Checkpoint

        return int(Checkpoint.manifest(path).get("metadata", {}).get("frames", -1))
    except _read_errors():
        return -1


def error_reason(error: BaseException) -> str:
    """The informative line of a load error (a shape mismatch names both shapes)."""
    lines = [line.strip() for line in str(error).splitlines() if line.strip()]
    for line in lines:
        if line.startswith(("size mismatch", "Missing key", "Unexpected key")):
            return line
    return lines[0] if lines else type(error).__name__


AVERAGED = "averaged_q_network"
"""The checkpoint component of the moving average of the Q network (``optim.ema``)."""
NEWEST_RUN = "latest"
"""``checkpoint=latest``: the newest run under ``outputs/`` (its ``best.pt``)."""
RUNS_ROOT = Path("outputs")


def newest_run(root: Path = RUNS_ROOT) -> Path:
    """The run dir under ``root`` whose ``checkpoints/latest.pt`` was written last."""
    newest = sorted(root.glob(f"**/{CHECKPOINT_DIR}/{LATEST}"), key=lambda p: p.stat().st_mtime)
    if not newest:
        raise CheckpointLoadError(f"checkpoint=latest: no run with a checkpoint under {root}/")
    return newest[-1].parent.parent


def resolve_checkpoint(path: str | Path) -> Path:
    """A checkpoint file from a file path, a run dir (its ``best.pt``) or ``latest`` (the
    newest run under ``outputs/``, its ``best.pt``)."""
    if str(path) == NEWEST_RUN and not Path(path).exists():
        path = newest_run()
    path = Path(path).expanduser()
    if path.is_dir():
        for candidate in (path / CHECKPOINT_DIR / BEST, path / BEST):
            if candidate.is_file():
                return candidate
        raise CheckpointLoadError(f"{path}: directory holds no {CHECKPOINT_DIR}/{BEST}")
    if not path.exists():
        raise CheckpointLoadError(f"{path}: no such checkpoint file")
    if path.stat().st_size == 0:
        raise CheckpointLoadError(f"{path}: empty file, not a checkpoint")
    return path


def load_components(path: Path, **components: Any) -> None:
    """Load the named components of the checkpoint at ``path`` into the objects given."""
    from torchrl.checkpoint import Checkpoint

    try:
        Checkpoint(**components).load(path, components=list(components))
    except _read_errors() as error:
        raise CheckpointLoadError(
            f"{path}: not a readable checkpoint ({error_reason(error)})"
        ) from error
