"""``resume=RUN_DIR``: find an interrupted run's config and check that it is a run dir."""

from __future__ import annotations

from pathlib import Path

from omegaconf import DictConfig, OmegaConf

from circle_agent.run.checkpoint import (
    CHECKPOINT_DIR,
    CheckpointLoadError,
    RunCheckpoints,
    read_config,
)


class ResumeError(ValueError):
    """``resume=`` names something that is not a resumable run dir."""


def prepare_resume(cfg: DictConfig) -> tuple[DictConfig, Path]:
    """The run's own config (from its newest readable checkpoint) and its dir.

    Everything on the command line but ``resume`` is ignored: the run goes on
    with the config it started with, up to its original budget.
    """
    run_dir = Path(cfg.resume).expanduser()
    if not run_dir.is_dir():
        raise ResumeError(f"resume={cfg.resume}: no such directory")
    if not (run_dir / CHECKPOINT_DIR).is_dir():
        raise ResumeError(f"resume={cfg.resume}: not a run dir (no {CHECKPOINT_DIR}/ folder)")
    for path in RunCheckpoints(run_dir).resume_candidates():
        try:
            saved = read_config(path)
        except CheckpointLoadError:
            continue
        OmegaConf.set_struct(saved, False)
        saved.resume = str(run_dir)
        OmegaConf.set_struct(saved, True)
        return saved, run_dir
    raise ResumeError(f"resume={cfg.resume}: {CHECKPOINT_DIR}/ holds no readable checkpoint")
