"""The job's memory: the kernel's peaks count a joined worker; the tree's resident
memory counts a live child, and the pages it shares with its parent once."""

from __future__ import annotations

import multiprocessing
import resource
import sys

import pytest

from circle_agent.run.memory import peak_rss_total_mb, resident_tree_mb


def _hold(megabytes: int, ready=None, done=None) -> None:
    block = bytearray(megabytes * 1024 * 1024)
    block[::4096] = b"\x01" * len(block[::4096])  # touch every page: resident
    if ready is not None:
        ready.set()
        done.wait(60)


def test_peak_rss_total_adds_a_joined_child_s_peak():
    child = multiprocessing.get_context("spawn").Process(target=_hold, args=(300,))
    child.start()
    child.join()
    assert child.exitcode == 0
    own = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    # The spawned child's peak (the 300 MB it touched and more) is now in the total.
    assert peak_rss_total_mb() - own >= 300


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_resident_tree_counts_a_live_child_and_shared_pages_once():
    context = multiprocessing.get_context("fork")
    alone = resident_tree_mb()
    shared = bytearray(200 * 1024 * 1024)
    shared[::4096] = b"\x01" * len(shared[::4096])
    ready, done = context.Event(), context.Event()
    child = context.Process(target=_hold, args=(100, ready, done))
    child.start()
    try:
        assert ready.wait(60)
        together = resident_tree_mb()
    finally:
        done.set()
        child.join()
    # The child's own 100 MB count; the 200 MB it shares with this process, once.
    assert 290 <= together - alone <= 360
