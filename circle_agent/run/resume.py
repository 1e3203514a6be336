"""``resume=RUN_DIR``: the run's own config, its progress, and the overrides it may take.

A resumed run goes on with the config it started with. Beside ``resume=``
only the budget may change (:data:`BUDGET_OVERRIDES`): ``collector.total_frames``
and ``train.stop_when`` continue the same run dir and wandb run to the new
budget. Any other override is refused, never ignored.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from hydra.core.override_parser.overrides_parser import OverridesParser
from hydra.errors import HydraException
from omegaconf import DictConfig, OmegaConf

from circle_agent.run.checkpoint import CHECKPOINT_DIR, CheckpointLoadError, RunCheckpoints
from circle_agent.run.checkpoint_reader import read_config, read_progress

BUDGET_OVERRIDES = ("collector.total_frames", "train.stop_when")
"""The keys a resume may change: how long the run goes on, nothing of how it learns."""


class ResumeError(ValueError):
    """``resume=`` names something that is not a resumable run dir, or an override
    that cannot change in a resumed run."""


@dataclass
class Resume:
    """A run to continue: its config (with the budget overrides applied), dir and progress."""

    cfg: DictConfig
    run_dir: Path
    checkpoint: Path
    progress: dict[str, Any]

    @property
    def frames(self) -> int:
        return int(self.progress.get("frames", 0))

    def finished(self) -> str | None:
        """One line saying why there is nothing left to collect, or ``None``."""
        budget = self.cfg.collector.total_frames
        if self.frames >= budget:
            return (
                f"run dir {self.run_dir} is finished: {self.frames} frames of its "
                f"{budget}-frame budget; train it longer with collector.total_frames=N"
            )
        stop_when = self.cfg.train.stop_when.name
        first = self.progress.get("first_success_frames")
        if stop_when != "never" and first is not None:
            return (
                f"run dir {self.run_dir} is finished: {self.frames} frames, stopped by "
                f"train.stop_when={stop_when} (first at {first} frames); "
                f"train it on with train.stop_when=never"
            )
        return None


def check_overrides(overrides: list[str]) -> list[str]:
    """The budget keys among the command line's ``overrides``; any other key
    (but ``resume``) raises :class:`ResumeError` naming it."""
    try:
        parsed = OverridesParser.create().parse_overrides(overrides)
    except HydraException as error:  # Hydra parsed them already; kept for direct callers
        raise ResumeError(str(error).splitlines()[0]) from None
    keys = []
    for override in parsed:
        key = override.key_or_group
        if key == "resume":
            continue
        if key not in BUDGET_OVERRIDES or override.is_delete():
            allowed = " and ".join(BUDGET_OVERRIDES)
            raise ResumeError(
                f"{override.input_line}: a resumed run keeps its own config; "
                f"only {allowed} can change beside resume="
            )
        keys.append(key)
    return keys


def prepare_resume(cfg: DictConfig, overrides: list[str] | None = None) -> Resume:
    """The run named by ``cfg.resume``, from its newest checkpoint with a readable
    config and progress; ``overrides`` (Hydra's task overrides) may change its budget."""
    budget_keys = check_overrides(overrides or [])
    run_dir = Path(cfg.resume).expanduser()
    if not run_dir.is_dir():
        raise ResumeError(f"resume={cfg.resume}: no such directory")
    if not (run_dir / CHECKPOINT_DIR).is_dir():
        raise ResumeError(f"resume={cfg.resume}: not a run dir (no {CHECKPOINT_DIR}/ folder)")
    for path in RunCheckpoints(run_dir).resume_candidates():
        try:
            saved = read_config(path)
            progress = read_progress(path)
        except CheckpointLoadError:
            continue
        OmegaConf.set_struct(saved, False)
        saved.resume = str(run_dir)
        for key in budget_keys:
            OmegaConf.update(saved, key, OmegaConf.select(cfg, key))
        OmegaConf.set_struct(saved, True)
        return Resume(saved, run_dir, path, progress)
    raise ResumeError(f"resume={cfg.resume}: {CHECKPOINT_DIR}/ holds no readable checkpoint")
