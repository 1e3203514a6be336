"""Run a study: each arm's unfinished seeds as one Hydra multirun of the training app.

For an arm the runner starts, in a subprocess::

    python -m circle_agent.train -m seed=<unfinished seeds> <study, arm and command-line
        overrides> train.progress_bar=false [hydra overrides]
        hydra.sweep.dir=<study dir>/<arm> hydra.sweep.subdir=seed${seed}

so the job dirs are ``<study dir>/<arm>/seed<k>/`` and any Hydra launcher
(``hydra/launcher=joblib``, ``ray_cluster``, ``submitit_slurm``) runs them. Its
output goes to ``<study dir>/<arm>/study.log``. Before anything starts, every
existing job dir is checked: finished jobs are skipped, a job dir made with
other overrides, or whose config is not what those overrides compose to now (a
default changed since), stops the study (exit 2, nothing touched), and unfinished or
damaged ones are renamed ``seed<k>.incomplete-<n>`` and run again. A failed
job does not stop the study; it is named at the end and the exit code is 1.
SIGINT/SIGTERM are passed to the running sweep, whose jobs stop after their
current batch; the same command later redoes them.
"""

from __future__ import annotations

import os
import re
import shlex
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

from circle_agent.common.signals import CaughtStopSignals
from circle_agent.study.jobs import (
    DAMAGED,
    MISMATCH,
    MISSING,
    Job,
    config_difference,
    config_digest,
    inspect_job,
    set_aside,
)
from circle_agent.study.results import read_kept_rows
from circle_agent.study.spec import Arm, Options, Study, StudyError, job_overrides

SAFE_PATH = re.compile(r"^[A-Za-z0-9_./-]+$")


@dataclass
class ArmPlan:
    """An arm's jobs on disk, and the rows of ``study.reuse`` that stand in for some."""

    arm: Arm
    overrides: list[str]
    jobs: dict[int, Job] = field(default_factory=dict)
    kept: dict[int, dict] = field(default_factory=dict)
    _composed: dict | None = field(default=None, init=False, repr=False)

    def asked(self, seed: int) -> list[str]:
        return [f"seed={seed}", *self.overrides]

    @property
    def composed(self) -> dict:
        """The config the arm's jobs compose to now (that of seed 0; seeds differ in
        ``seed`` alone), composed once."""
        if self._composed is None:
            self._composed = composed_config(self.asked(0))
        return self._composed

    @property
    def digest(self) -> str:
        return config_digest(self.composed)

    @property
    def unfinished(self) -> list[int]:
        return [
            seed for seed, job in self.jobs.items() if not job.finished and seed not in self.kept
        ]


def inspect_arms(study: Study, options: Options) -> list[ArmPlan]:
    """Every job of the study as it stands on disk."""
    plans = []
    for arm in study.arms:
        plan = ArmPlan(arm, job_overrides(arm, options))
        for seed in arm.seed_range:
            path = options.dir / arm.name / f"seed{seed}"
            plan.jobs[seed] = inspect_job(path, plan.asked(seed))
        plans.append(plan)
    return plans


def composed_config(overrides: list[str]) -> dict:
    """The job config ``python -m circle_agent.train`` composes for ``overrides`` now,
    as Hydra writes it to ``.hydra/config.yaml`` (unresolved, enums as names)."""
    from hydra import compose, initialize_config_dir
    from omegaconf import OmegaConf

    from circle_agent.run.config import CONF_DIR

    with initialize_config_dir(str(CONF_DIR), version_base=None):
        cfg = compose("config", overrides=overrides)
    return OmegaConf.to_container(cfg, resolve=False, enum_to_str=True)


def mark_stale_configs(plans: list[ArmPlan]) -> None:
    """Mark as mismatches the finished job dirs whose recorded config differs from their
    arm's now (unfinished ones are redone anyway)."""
    for plan in plans:
        finished = [(seed, job) for seed, job in plan.jobs.items() if job.finished]
        if not finished:
            continue
        for _, job in finished:
            if difference := config_difference(job.config, plan.composed):
                job.state, job.reason = MISMATCH, f"another config: {difference}"


def refuse_mismatches(plans: list[ArmPlan]) -> None:
    for plan in plans:
        for job in plan.jobs.values():
            if job.state == MISMATCH:
                raise StudyError(
                    f"{job.path} was made by another command ({job.reason}); not reusing it: "
                    "pass another study.dir=PATH or move that dir away"
                )


def keep_rows(plans: list[ArmPlan], files: list[tuple[Path, list[dict]]]) -> None:
    """Let rows of earlier ``results.csv`` files stand in for the jobs that have no
    finished dir here: a row of the job's seed made with the config its arm composes to
    now (its ``config_digest``), whichever arm or study it was made for, the first file's
    first. The first file is the study's own: a row there of the arm's name and seed made
    with another config is refused, as a default or an override changed since."""
    by_digest: dict[tuple[str, int], dict] = {}
    for _, rows in reversed(files):
        by_digest.update({(row["config_digest"], row["seed"]): row for row in rows})
    source, own_rows = files[0]
    own = {(row["arm"], row["seed"]): row for row in own_rows}
    for plan in plans:
        for seed, job in plan.jobs.items():
            if job.finished:
                continue
            row = by_digest.get((plan.digest, seed))
            if row is not None:
                plan.kept[seed] = {**row, "arm": plan.arm.name}
            elif (stale := own.get((plan.arm.name, seed))) is not None:
                raise StudyError(
                    f"{source}: the row of {plan.arm.name} seed {seed} was made with another "
                    f"config (digest {stale['config_digest']}, now {plan.digest}: a default or "
                    "an override changed since); not reusing it"
                )


def _hydra_value(path: Path) -> str:
    text = str(path)
    if not SAFE_PATH.match(text):
        if "'" in text or "\\" in text:
            raise StudyError(f"study.dir: cannot pass {text!r} to Hydra (quote or backslash)")
        text = f"'{text}'"
    return text


def sweep_command(plan: ArmPlan, seeds: list[int], arm_dir: Path, options: Options) -> list[str]:
    return [
        sys.executable, "-m", "circle_agent.train", "-m",
        "seed=" + ",".join(map(str, seeds)),
        *plan.overrides,
        "train.progress_bar=false",
        *options.hydra,
        f"hydra.sweep.dir={_hydra_value(arm_dir.resolve())}",
        "hydra.sweep.subdir=seed${seed}",
    ]


class Forwarded(CaughtStopSignals):
    """While a sweep runs: SIGINT and SIGTERM go to it and every process it started, and
    are remembered.

    The sweep leads its own process group (``launch``). A launcher's workers (joblib's
    loky processes) run the training jobs; signalled through the sweep's process alone,
    they would outlive it and go on training into the study dir.
    """

    def __init__(self, process: subprocess.Popen) -> None:
        super().__init__()
        self.process = process

    def _handle(self, signum: int, frame: object) -> None:
        super()._handle(signum, frame)
        if self.process.poll() is None:
            os.killpg(self.process.pid, signum)


def launch(plan: ArmPlan, seeds: list[int], options: Options) -> tuple[int, int | None]:
    """Run the sweep of ``seeds``; returns its exit code and the signal that stopped it."""
    arm_dir = options.dir / plan.arm.name
    arm_dir.mkdir(parents=True, exist_ok=True)
    command = sweep_command(plan, seeds, arm_dir, options)
    with (arm_dir / "study.log").open("a") as log:
        log.write(f"\n# {time.strftime('%Y-%m-%d %H:%M:%S')} {shlex.join(command)}\n")
        log.flush()
        process = subprocess.Popen(
            command, stdout=log, stderr=subprocess.STDOUT, start_new_session=True
        )
        with Forwarded(process) as forwarded:
            code = process.wait()
    return code, forwarded.signal


def _startup_error(log: Path) -> str:
    lines = [line for line in log.read_text().splitlines() if line.startswith("error:")]
    return lines[-1].removeprefix("error:").strip() if lines else "see the log"


def run_arm(plan: ArmPlan, options: Options) -> tuple[list[int], int | None]:
    """Set aside the arm's unfinished job dirs and run them; returns the failed seeds."""
    seeds = plan.unfinished
    for seed in seeds:
        job = plan.jobs[seed]
        if job.state == MISSING:
            continue
        moved = set_aside(job.path)
        stream = sys.stderr if job.state == DAMAGED else sys.stdout
        print(f"{job.path}: {job.state} ({job.reason}); set aside as {moved.name}, "
              "running it again", file=stream)
    log = options.dir / plan.arm.name / "study.log"
    print(f"{plan.arm.name}: running seeds {','.join(map(str, seeds))} (log: {log})",
          flush=True)
    code, stopped_by = launch(plan, seeds, options)
    if code == 2 and not any((log.parent / f"seed{seed}").exists() for seed in seeds):
        raise StudyError(f"the training app refused arm {plan.arm.name}: {_startup_error(log)}")
    for seed in seeds:
        plan.jobs[seed] = inspect_job(plan.jobs[seed].path, plan.asked(seed))
    failed = plan.unfinished
    for seed in failed:
        job = plan.jobs[seed]
        print(f"{plan.arm.name}: seed {seed} did not finish ({job.reason or job.state}); "
              f"see {log}", file=sys.stderr)
    return failed, stopped_by


def run_study(study: Study, options: Options) -> tuple[list[ArmPlan], dict[str, list[int]]]:
    """Launch what is unfinished (unless ``study.launch=false``); returns the jobs and
    the failed seeds of each arm. Raises :class:`Interrupted` after a signal."""
    plans = inspect_arms(study, options)
    if options.launch:
        mark_stale_configs(plans)
    refuse_mismatches(plans)
    if options.reuse:
        keep_rows(plans, [(path, read_kept_rows(path)) for path in options.reuse])
    total = sum(len(plan.jobs) for plan in plans)
    kept = sum(len(plan.kept) for plan in plans)
    done = sum(job.finished for plan in plans for job in plan.jobs.values())
    print(f"study {study.name}: {len(plans)} arm(s), {total} job(s) in {options.dir}; "
          f"{done} finished earlier (skipped), "
          + (f"{kept} kept from {', '.join(map(str, options.reuse))}, "
             if options.reuse else "")
          + f"{total - done - kept} to run"
          + ("" if options.launch else " (not launched: study.launch=false)"), flush=True)
    failed: dict[str, list[int]] = {}
    if not options.launch:
        return plans, failed
    for plan in plans:
        if not plan.unfinished:
            continue
        seeds, stopped_by = run_arm(plan, options)
        if seeds:
            failed[plan.arm.name] = seeds
        if stopped_by is not None:
            raise Interrupted(stopped_by)
    return plans, failed


class Interrupted(Exception):
    """The study was stopped by a signal while a sweep ran."""

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum
