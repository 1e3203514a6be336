"""How long this process has existed: start-up measured from the process's own start.

``time.perf_counter()`` starts counting somewhere arbitrary, and a run's own
clock starts after Python's imports. The kernel records when each process
started (``/proc/self/stat``, field 22, in clock ticks since boot); with the
time since boot (``CLOCK_BOOTTIME``) that gives the process's age, imports
included, to the kernel's tick (10 ms here).
"""

from __future__ import annotations

import os
import time
from pathlib import Path


def process_age_s() -> float | None:
    """Seconds since this process started (``None`` where ``/proc`` is not Linux's)."""
    try:
        fields = Path("/proc/self/stat").read_text().rsplit(")", 1)[1].split()
        started = int(fields[19]) / os.sysconf("SC_CLK_TCK")
        return time.clock_gettime(time.CLOCK_BOOTTIME) - started
    except (OSError, ValueError, IndexError, AttributeError):
        return None
