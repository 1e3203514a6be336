"""Memory of a training job: the trainer and the processes it started.

:func:`peak_rss_total_mb` adds the kernel's own peak figures, ``ru_maxrss`` of
this process (``RUSAGE_SELF``) and of its largest finished child
(``RUSAGE_CHILDREN``: the collector worker, once the collector has shut down
and joined it). The kernel records each peak exactly, at no cost while the run
goes. The sum is an upper bound of the two processes' simultaneous total:
their peaks need not coincide, and the pages a forked worker still shares with
the trainer (torch's libraries, the parent's heap before the fork) are counted
in both. Children not yet joined, and Ray actors (children of Ray's own
daemon), are not counted.

:func:`resident_tree_mb` is the other view, taken at one moment: the
proportional set size (``Pss`` of ``/proc/<pid>/smaps_rollup``) summed over
this process and its descendants, so that a page the trainer shares with its
worker counts once, split between them. Reading it walks the page tables
(milliseconds per process), so the trainer takes it once, at the end of its
run, when the replay buffer is fullest. Linux only; ``None`` elsewhere.
"""

from __future__ import annotations

import os
import resource
from pathlib import Path

PROC = Path("/proc")


def _maxrss_mb(who: int) -> float:
    # Linux reports kilobytes.
    return resource.getrusage(who).ru_maxrss / 1024


def peak_rss_mb() -> float:
    """This process's peak resident memory so far, in MB."""
    return _maxrss_mb(resource.RUSAGE_SELF)


def peak_rss_total_mb() -> float:
    """This process's peak plus that of its largest joined child process, in MB."""
    return peak_rss_mb() + _maxrss_mb(resource.RUSAGE_CHILDREN)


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
