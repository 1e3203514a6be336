"""The job's memory: each process's own peak, the collector's workers' read by a hook
while they run; the tree's resident memory counts a live child, and the pages it
shares with its parent once."""

from __future__ import annotations

import multiprocessing
import resource
import subprocess
import sys
from types import SimpleNamespace

import pytest

from circle_agent.run.hooks import RunMemory
from circle_agent.run.memory import peak_rss_mb, resident_tree_mb

linux_only = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")


def _hold(megabytes: int, ready=None, done=None) -> None:
    block = bytearray(megabytes * 1024 * 1024)
    block[::4096] = b"\x01" * len(block[::4096])  # touch every page: resident
    if ready is not None:
        ready.set()
        done.wait(60)


@linux_only
def test_a_workers_peak_is_read_while_it_runs_and_kept_once_it_has_ended():
    context = multiprocessing.get_context("spawn")
    ready, done = context.Event(), context.Event()
    child = context.Process(target=_hold, args=(300, ready, done))
    child.start()
    memory = RunMemory(SimpleNamespace(procs=[child]))
    try:
        assert ready.wait(60)
        memory.after_batch(None)
    finally:
        done.set()
        child.join()
    assert 300 <= memory.worker_peak_mb < 600  # the 300 MB it touched, the interpreter
    read = memory.worker_peak_mb
    memory.at_end(None)  # ended (a signal stopped it, say): the last reading holds
    assert memory.worker_peak_mb == read
    assert RunMemory(object()).worker_peak_mb is None  # an in-process collector


@linux_only
def test_a_later_job_of_the_process_restarts_its_peak():
    block = bytearray(300 * 1024 * 1024)
    block[::4096] = b"\x01" * len(block[::4096])
    del block  # returned to the system; the peak stays
    before = peak_rss_mb()
    RunMemory(object(), restart=True)
    assert peak_rss_mb() <= before - 250


@linux_only
def test_a_program_started_by_a_large_process_reports_its_own_peak():
    """The kernel's ``ru_maxrss`` of a process that ``exec``ed after ``subprocess``'s
    ``vfork`` is its parent's peak; ``peak_rss_mb`` is the process's own."""
    block = bytearray(300 * 1024 * 1024)
    block[::4096] = b"\x01" * len(block[::4096])
    code = ("import resource; from circle_agent.run.memory import peak_rss_mb; "
            "print(peak_rss_mb(), resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024)")
    done = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True,
                          text=True)
    own, kernels = map(float, done.stdout.split())
    assert own < 100 and kernels >= 300
    assert resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024 >= 300
    del block


@linux_only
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
