"""Memory of a training job: the trainer and the processes it started.

Each figure is the kernel's own record of one process's peak resident memory
(``VmHWM`` in ``/proc/<pid>/status``), exact and free while the run goes.
:class:`~circle_agent.run.hooks.RunMemory`, a hook, reads the collector's worker
processes' peaks after each batch and at the run's end, so a worker that a signal
ended before the trainer's summary still counts. ``summary.json``'s
``peak_rss_total_mb`` adds them to the trainer's (:func:`peak_rss_mb`): an upper bound
of the trainer's and workers' total at any one moment, since their peaks need not
coincide and the pages a forked worker still shares with the trainer (torch's
libraries, the parent's heap before the fork) are counted in both. A forked
evaluation runs beside them; its peak comes from ``os.wait4`` when it is reaped
(``run/forked_evaluation.py``) and is reported apart. Neither wandb's service nor
Ray's actors (children of Ray's own daemon) are counted. ``VmHWM`` covers the life of
a process; the later jobs of a multirun in one process restart the trainer's
(``clear_refs``), so that each job's figure is its own.

The kernel's ``ru_maxrss`` is read only where ``/proc`` is missing: a process that
``exec``s is recorded at the peak of the memory it left, which after a ``vfork`` (as
``subprocess`` starts a program) is its parent's. So ``RUSAGE_CHILDREN`` counted a
run's trainer a second time through wandb's service, and a trainer started by a
large process (a test, a study runner) reported that process's peak as its own.

:func:`resident_tree_mb` is the other view, taken at one moment: the
proportional set size (``Pss`` of ``/proc/<pid>/smaps_rollup``) summed over
this process and its descendants, so that a page the trainer shares with its
worker counts once, split between them. Reading it walks the page tables
(milliseconds per process), so the trainer takes it once, at the end of its
run, when the replay buffer is fullest. Linux only; ``None`` elsewhere.
"""

from __future__ import annotations

import contextlib
import os
import resource
import sys
from pathlib import Path

PROC = Path("/proc")


def ru_maxrss_mb(usage: resource.struct_rusage) -> float:
    """``ru_maxrss`` in MB: Linux reports kilobytes, macOS bytes."""
    return usage.ru_maxrss / (2**20 if sys.platform == "darwin" else 1024)


def peak_rss_mb() -> float:
    """This process's peak resident memory so far (its own ``VmHWM`` where ``/proc``
    has it, else ``ru_maxrss``), in MB."""
    own = process_peak_mb(os.getpid())
    return own if own is not None else ru_maxrss_mb(resource.getrusage(resource.RUSAGE_SELF))


def restart_peak() -> None:
    """Restart this process's ``VmHWM`` from its current resident memory (Linux's
    ``clear_refs``; nothing where it is missing)."""
    with contextlib.suppress(OSError):
        (PROC / "self" / "clear_refs").write_text("5")


def process_peak_mb(pid: int) -> float | None:
    """The peak resident memory of the live process ``pid`` so far (``VmHWM``), in MB;
    ``None`` where it cannot be read (no ``/proc``, the process ended)."""
    try:
        lines = (PROC / str(pid) / "status").read_text().splitlines()
    except OSError:
        return None
    return next((int(line.split()[1]) / 1024 for line in lines if line.startswith("VmHWM:")),
                None)


def _children(pid: int) -> list[int]:
    children = []
    for tasks in (PROC / str(pid) / "task").glob("*/children"):
        try:
            children += [int(child) for child in tasks.read_text().split()]
        except OSError:  # the thread ended
            continue
    return children


def _pss_kb(pid: int) -> int:
    try:
        lines = (PROC / str(pid) / "smaps_rollup").read_text().splitlines()
    except OSError:  # the process ended
        return 0
    return next((int(line.split()[1]) for line in lines if line.startswith("Pss:")), 0)


def resident_tree_mb(pid: int | None = None) -> float | None:
    """The memory that process ``pid`` (default: this one) and all its descendants hold
    at this moment, shared pages counted once (summed ``Pss``), in MB."""
    root = os.getpid() if pid is None else pid
    if not (PROC / str(root) / "smaps_rollup").exists():
        return None
    pids, total = [root], 0
    while pids:
        current = pids.pop()
        total += _pss_kb(current)
        pids += _children(current)
    return total / 1024
