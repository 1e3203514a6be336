"""The ``python -m circle_agent.train`` CLI: Hydra composes the config, one training job runs.

Hydra composes the config from ``conf/`` (any ``group=option`` or
``key=value`` override, ``-m`` for sweeps); the run writes into its Hydra run
dir. ``resume=RUN_DIR`` continues an interrupted run in its own dir, with its
own config, up to its original budget. The training loop (torchrl, dm_control)
is imported when the job starts, so that ``--help`` and Hydra's config errors
come without it.
"""

from __future__ import annotations

import sys
from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from hydra.types import RunMode
from omegaconf import DictConfig

from circle_agent.run.checkpoint import CheckpointLoadError
from circle_agent.run.cli import hydra_entry_point, task_started
from circle_agent.run.config import CONF_DIR, ConfigError, validate


def _fail(message: str) -> None:
    """One line on stderr and exit 2 -- or, inside a sweep, an exception that
    fails this job only (the sweep goes on and reports it at the end)."""
    if HydraConfig.get().mode == RunMode.MULTIRUN:
        raise ConfigError(message) from None
    print(f"error: {message}", file=sys.stderr)
    raise SystemExit(2)


@hydra.main(version_base=None, config_path=str(CONF_DIR), config_name="config")
def hydra_main(cfg: DictConfig) -> float | None:
    """Hydra entry point; returns the final evaluation's score (higher is better, for sweepers)."""
    task_started()
    from circle_agent.run.resume import ResumeError, prepare_resume
    from circle_agent.run.trainer import train
    from circle_agent.run.workarounds import pandas_probe_skipped

    hydra_cfg = HydraConfig.get()
    run_dir = Path(hydra_cfg.runtime.output_dir)
    resuming = bool(cfg.resume)
    try:
        if resuming:
            cfg, run_dir = prepare_resume(cfg)
        validate(cfg)
    except (ConfigError, ResumeError, CheckpointLoadError) as error:
        _fail(str(error))
    run_name = hydra_cfg.job.override_dirname or "default"
    with pandas_probe_skipped():
        summary = train(cfg, run_dir, run_name, resume=resuming)
    return summary["final_score"]


main = hydra_entry_point(hydra_main)
"""The console entry point: Hydra's start-up errors become one line (exit 2)."""
