"""The run dir lock: one trainer per dir, stale locks taken over, released by its owner."""

from __future__ import annotations

import json
import logging
import os
import socket
import subprocess

import pytest

from circle_agent.run.lock import LOCK_FILE, RunDirLock, RunDirLocked
from circle_agent.run.trainer import train
from tests.conftest import REPO_ROOT, TINY_RUN, compose_config, run_module


def write_lock(run_dir, **record):
    run_dir.mkdir(parents=True, exist_ok=True)
    (run_dir / LOCK_FILE).write_text(json.dumps(record))


def dead_pid() -> int:
    process = subprocess.Popen(["true"])
    process.wait()  # reaped: the pid names no process now
    return process.pid


def test_a_live_lock_refuses_a_second_owner_naming_the_holder(tmp_path):
    with RunDirLock(tmp_path) as lock:
        record = json.loads(lock.path.read_text())
        assert record["pid"] == os.getpid() and record["host"] == socket.gethostname()
        with pytest.raises(RunDirLocked) as info:
            RunDirLock(tmp_path).acquire()
        message = str(info.value)
        assert f"pid {os.getpid()} on host {socket.gethostname()}" in message
        assert "\n" not in message
        with pytest.raises(RunDirLocked):  # a trainer refuses before building anything
            train(compose_config([*TINY_RUN, "logger=none"]), tmp_path)
        assert sorted(p.name for p in tmp_path.iterdir()) == [LOCK_FILE]
    assert not (tmp_path / LOCK_FILE).exists()  # released on leaving the block


def test_a_lock_of_another_host_is_never_taken_over(tmp_path):
    write_lock(tmp_path, pid=dead_pid(), host="elsewhere", started=None)
    with pytest.raises(RunDirLocked, match="on host elsewhere"):
        RunDirLock(tmp_path).acquire()


@pytest.mark.parametrize("holder", ["dead pid", "reused pid"])
def test_a_stale_lock_is_taken_over_with_a_warning(tmp_path, caplog, holder):
    if holder == "dead pid":
        record = dict(pid=dead_pid(), host=socket.gethostname(), started=None)
    else:  # a live process with the holder's pid, started later than the holder
        record = dict(pid=os.getpid(), host=socket.gethostname(), started="1")
    write_lock(tmp_path, **record)
    with caplog.at_level(logging.WARNING), RunDirLock(tmp_path) as lock:
        assert json.loads(lock.path.read_text())["pid"] == os.getpid()
    assert f"taking over the stale lock {tmp_path / LOCK_FILE}" in caplog.text
    assert f"pid {record['pid']}" in caplog.text
    assert not (tmp_path / LOCK_FILE).exists()


def test_only_the_process_that_took_the_lock_releases_it(tmp_path):
    lock = RunDirLock(tmp_path)
    lock.acquire()
    child = os.fork()
    if child == 0:  # a forked worker leaving its copy of the block
        lock.release()
        os._exit(0)
    os.waitpid(child, 0)
    assert (tmp_path / LOCK_FILE).exists()
    lock.release()
    assert not (tmp_path / LOCK_FILE).exists()


def test_the_train_command_refuses_a_locked_run_dir_in_one_line(tmp_path):
    run_dir = tmp_path / "run"
    with RunDirLock(run_dir):
        result = run_module(
            "circle_agent.train", [*TINY_RUN, f"hydra.run.dir={run_dir}"], REPO_ROOT
        )
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith(f"error: run dir {run_dir} is in use by pid {os.getpid()}")
    assert not (run_dir / "checkpoints").exists() and not (run_dir / "wandb").exists()
    # Refused before Hydra starts: the holder's config files are not rewritten.
    assert not (run_dir / ".hydra").exists()
