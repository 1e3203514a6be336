"""Peak resident memory of a training job: the trainer and its collector workers.

:func:`peak_rss_total_mb` adds the kernel's own peak figures, ``ru_maxrss`` of
this process (``RUSAGE_SELF``) and of its largest finished child
(``RUSAGE_CHILDREN``: the collector worker, once the collector has shut down
and joined it). Chosen over sampling ``/proc`` because the kernel records
each peak exactly, at no cost while the run goes and without a sampling
thread that could miss a short peak. The sum is an upper bound of the two
processes' simultaneous total: their peaks need not coincide, and the pages
a forked worker still shares with the trainer are counted in both.
Children that are not yet joined, and Ray actors (children of Ray's own
daemon), are not counted.
"""

from __future__ import annotations

import resource


def _maxrss_mb(who: int) -> float:
    # Linux reports kilobytes.
    return resource.getrusage(who).ru_maxrss / 1024


def peak_rss_total_mb() -> float:
    """This process's peak plus that of its largest joined child process, in MB."""
    return _maxrss_mb(resource.RUSAGE_SELF) + _maxrss_mb(resource.RUSAGE_CHILDREN)
