"""Hydra callbacks of a sweep: one keeps it going past failed jobs and names them at the
end; one turns garbage collection on as a multirun starts.

Hydra's basic launcher runs every job of a sweep even when one raises; the
sweeper then re-raises the first failure, so the process exits non-zero.
This callback prints one line per failed job as it ends, and a summary of
all of them when the process exits.
"""

from __future__ import annotations

import atexit
import sys
from typing import Any

from hydra.core.utils import JobReturn, JobStatus
from hydra.experimental.callback import Callback
from omegaconf import DictConfig, OmegaConf

from circle_agent.run.startup import collection_resumed


class SweepFailures(Callback):
    """Collects the failed jobs of a run or sweep; reports them once at exit."""

    def __init__(self) -> None:
        self.failures: list[tuple[int, str, str]] = []
        self._registered = False

    def on_job_end(self, config: DictConfig, job_return: JobReturn, **kwargs: Any) -> None:
        if job_return.status != JobStatus.FAILED:
            return
        job = config.hydra.job
        num = OmegaConf.select(job, "num", default=None)  # unset outside a multirun
        if num is None:  # a single run: its error is printed as it is
            return
        error = job_return._return_value
        message = str(error).splitlines()[0] if str(error) else type(error).__name__
        overrides = job.override_dirname or "(no overrides)"
        self.failures.append((num, overrides, f"{type(error).__name__}: {message}"))
        print(f"job {num} ({overrides}) failed: {message}", file=sys.stderr)
        if not self._registered:
            atexit.register(self._report)
            self._registered = True

    def _report(self) -> None:
        print(f"{len(self.failures)} job(s) failed:", file=sys.stderr)
        for num, overrides, error in self.failures:
            print(f"  #{num} {overrides}: {error}", file=sys.stderr)


class CollectionResumedForSweeps(Callback):
    """A multirun turns garbage collection on before its first job, where the command
    paused it (``run/startup.py``)."""

    def on_multirun_start(self, config: DictConfig, **kwargs: Any) -> None:
        collection_resumed()
