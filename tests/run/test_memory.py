"""The job's peak memory counts its collector worker once the worker is joined."""

from __future__ import annotations

import multiprocessing
import resource

from circle_agent.run.memory import peak_rss_total_mb


def _hold(megabytes: int) -> None:
    block = bytearray(megabytes * 1024 * 1024)
    block[::4096] = b"\x01" * len(block[::4096])  # touch every page: resident


def test_peak_rss_total_adds_a_joined_child_s_peak():
    child = multiprocessing.get_context("spawn").Process(target=_hold, args=(300,))
    child.start()
    child.join()
    assert child.exitcode == 0
    own = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    # The spawned child's peak (the 300 MB it touched and more) is now in the total.
    assert peak_rss_total_mb() - own >= 300
