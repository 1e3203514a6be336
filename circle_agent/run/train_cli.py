"""The ``python -m circle_agent.train`` CLI: Hydra composes the config, one training job runs.

Hydra composes the config from ``conf/`` (any ``group=option`` or
``key=value`` override, ``-m`` for sweeps); the run writes into its Hydra run
dir, locked for the job (``run/lock.py``), and ends with a closing summary
on stdout (``run/closing.py``). ``resume=RUN_DIR`` continues an interrupted
run in its own dir, with its own config, up to its budget; beside it only
``collector.total_frames`` and ``train.stop_when`` may change (``run/resume.py``).
A run that has nothing left to collect says so in one line and exits 0.
A file of the run that cannot be written stops it with one line naming the
file (exit 1); the checkpoints written before stay whole. The training loop
(torchrl, dm_control) is imported when the job starts, so that ``--help`` and
Hydra's config errors come without it.
"""

from __future__ import annotations

import os
import shutil
import sys
from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from hydra.types import RunMode
from omegaconf import DictConfig

from circle_agent.run.checkpoint import CheckpointLoadError
from circle_agent.run.cli import hydra_entry_point, refuse_unknown_flags, task_started
from circle_agent.run.closing import closing_summary
from circle_agent.run.config import CONF_DIR, ConfigError, validate


def _fail(message: str, code: int = 2) -> None:
    """One line on stderr and exit ``code`` -- or, inside a sweep, an exception that
    fails this job only (the sweep goes on and reports it at the end)."""
    if HydraConfig.get().mode == RunMode.MULTIRUN:
        raise ConfigError(message) from None
    print(f"error: {message}", file=sys.stderr)
    raise SystemExit(code)


def _discard_resume_files(hydra_cfg) -> None:
    """Remove the ``.hydra/resume-<time>/`` files Hydra wrote for a resume that did not
    run (refused, finished, unreadable): the run dir stays as it was."""
    subdir = hydra_cfg.output_subdir
    if subdir and str(subdir).startswith(".hydra/resume-"):
        shutil.rmtree(Path(hydra_cfg.runtime.output_dir) / subdir, ignore_errors=True)


LIBRARY_LOGGERS = ("absl", "torchrl")
"""Loggers whose INFO lines (MuJoCo's GL backend and version, torchrl's storage, in colour)
say nothing a user acts on; their warnings still show."""


def quiet_library_loggers() -> None:
    """Only warnings and errors from :data:`LIBRARY_LOGGERS`, on the console and in
    ``train.log``, here and in the collector's worker processes (``RL_LOGGING_LEVEL``,
    which torchrl reads at import; a value the user set stays)."""
    import logging

    os.environ.setdefault("RL_LOGGING_LEVEL", "WARNING")
    for name in LIBRARY_LOGGERS:
        logging.getLogger(name).setLevel(logging.WARNING)


def _discard_new_run_dir(hydra_cfg) -> None:
    """Remove what Hydra wrote for a single run refused before it started (``.hydra/`` and
    ``train.log``), and the run dir with them if nothing else is in it and the command did
    not name it (``hydra.run.dir=``): a rejected command leaves no empty run behind."""
    if hydra_cfg.mode != RunMode.RUN:
        return  # a sweep reports its failed jobs, in their dirs
    run_dir = Path(hydra_cfg.runtime.output_dir)
    if not run_dir.is_dir() or not set(os.listdir(run_dir)) <= {".hydra", "train.log"}:
        return
    shutil.rmtree(run_dir / ".hydra", ignore_errors=True)
    (run_dir / "train.log").unlink(missing_ok=True)
    named = any(o.startswith("hydra.run.dir=") for o in hydra_cfg.overrides.hydra)
    if not named and not os.listdir(run_dir):
        run_dir.rmdir()
        if not os.listdir(run_dir.parent):  # outputs/<date>/, made for this run
            run_dir.parent.rmdir()


@hydra.main(version_base=None, config_path=str(CONF_DIR), config_name="config")
def hydra_main(cfg: DictConfig) -> float | None:
    """Hydra entry point; returns the final evaluation's score (higher is better, for sweepers)."""
    task_started()
    quiet_library_loggers()  # absl's, before dm_control comes in
    from circle_agent.run.lock import RunDirLocked
    from circle_agent.run.resume import ResumeError, prepare_resume
    from circle_agent.run.storage import StorageError
    from circle_agent.run.workarounds import pandas_probe_skipped, ray_left_out

    hydra_cfg = HydraConfig.get()
    run_dir = Path(hydra_cfg.runtime.output_dir)
    resuming = bool(cfg.resume)
    try:
        if resuming:
            resume = prepare_resume(cfg, list(hydra_cfg.overrides.task))
            cfg, run_dir = resume.cfg, resume.run_dir
        validate(cfg, list(hydra_cfg.overrides.task))
    except (ConfigError, ResumeError, CheckpointLoadError) as error:
        _discard_resume_files(hydra_cfg)
        if not resuming:
            _discard_new_run_dir(hydra_cfg)
        _fail(str(error))
    if resuming and resume.finished():
        _discard_resume_files(hydra_cfg)
        print(resume.finished())
        return None
    run_name = hydra_cfg.job.override_dirname or "default"
    # One run without Ray's collector: the only job of this process, and it needs no Ray.
    rayless = hydra_cfg.mode == RunMode.RUN and cfg.collector.kind != "ray"
    try:
        with pandas_probe_skipped(), ray_left_out(rayless):
            from circle_agent.run.trainer import train

            quiet_library_loggers()  # torchrl sets its own level when it is imported
            summary = train(cfg, run_dir, run_name, resume=resuming)
    except (RunDirLocked, CheckpointLoadError) as error:
        _discard_resume_files(hydra_cfg)
        _fail(str(error))
    except StorageError as error:
        _fail(str(error), code=1)
    except OSError as error:  # another file of the run (scalars, figures, logs)
        if error.filename is None:
            raise
        _fail(str(StorageError(error.filename, error)), code=1)
    closing = closing_summary(summary, run_dir, cfg.logger.kind)
    print(closing, flush=True)
    with (run_dir / "train.log").open("a") as log:  # the run dir keeps what was said
        log.write(closing + "\n")
    return summary["final_score"]


def refuse_a_held_run_dir(args: list[str]) -> None:
    """Exit 2 with one line if ``hydra.run.dir=DIR`` names a dir a live trainer holds.

    Hydra writes its ``.hydra/`` config files into the run dir before the job
    starts and meets the lock; checked here first, the holder's files stay its own.
    """
    from circle_agent.run.lock import RunDirLock, RunDirLocked

    for arg in args:
        key, _, value = arg.partition("=")
        if key.lstrip("+") != "hydra.run.dir" or "${" in value:
            continue
        try:
            RunDirLock(Path(value.strip("'\""))).refuse_if_held()
        except RunDirLocked as error:
            print(f"error: {error}", file=sys.stderr)
            raise SystemExit(2) from None


_hydra_entry_point = hydra_entry_point(hydra_main)


def main() -> None:
    """The console entry point: a held run dir and Hydra's start-up errors are one line
    (exit 2)."""
    refuse_unknown_flags("python -m circle_agent.train", sys.argv[1:], _config_keys)
    refuse_a_held_run_dir(sys.argv[1:])
    _hydra_entry_point()


def _config_keys() -> list[str]:
    """Every dotted key of the default training config."""
    from hydra import compose, initialize_config_dir
    from omegaconf import OmegaConf

    with initialize_config_dir(str(CONF_DIR), version_base=None):
        cfg = OmegaConf.to_container(compose("config"), resolve=False)

    def walk(node: object, prefix: str) -> list[str]:
        if not isinstance(node, dict):
            return [prefix]
        return [key for name, child in node.items() for key in walk(child, f"{prefix}{name}.")]

    return [key.rstrip(".") for key in walk(cfg, "")]
