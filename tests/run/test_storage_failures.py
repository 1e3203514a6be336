"""Failing storage loses nothing: a write that fails leaves the files before it whole,
and the run stops with one line naming the file and the OS error."""

from __future__ import annotations

import contextlib
import errno
import os
import re
import shutil
import subprocess
from collections.abc import Iterator
from pathlib import Path

import pytest
from torchrl.checkpoint import Checkpoint

from circle_agent.run.checkpoint import CHECKPOINT_DIR
from circle_agent.run.lock import LOCK_FILE
from circle_agent.run.storage import StorageError, write_text
from circle_agent.run.trainer import train
from tests.conftest import REPO_ROOT, TINY_RUN, compose_config, q_network_for, run_module

DISK_FULL = os.strerror(errno.ENOSPC)
SHORT_RUN = [*TINY_RUN, "collector.total_frames=64", "eval.interval=64", "logger=none"]
"""Two batches and one evaluation."""


def disk_full_after_a_partial_write(path: Path) -> None:
    path.write_bytes(b"PK\x03\x04 half an archive")
    raise OSError(errno.ENOSPC, DISK_FULL)


def assert_checkpoints_load(run_dir: Path, cfg) -> list[Path]:
    paths = sorted((run_dir / CHECKPOINT_DIR).glob("*.pt"))
    for path in paths:
        Checkpoint(q_network=q_network_for(cfg)).load(path, components=["q_network"])
    assert not list((run_dir / CHECKPOINT_DIR).glob(".*.tmp"))  # no staging file left
    return paths


def test_a_failing_checkpoint_write_keeps_the_earlier_ones(tmp_path, monkeypatch):
    cfg = compose_config([*TINY_RUN, "logger=none", "checkpoint.interval=64"])
    save = Checkpoint.save

    def third_step_fails(self, path, *args, **kwargs):
        if Path(path).name.startswith(".step-0000000192.pt."):
            disk_full_after_a_partial_write(Path(path))
        return save(self, path, *args, **kwargs)

    monkeypatch.setattr(Checkpoint, "save", third_step_fails)
    with pytest.raises(StorageError) as info:
        train(cfg, tmp_path)
    target = tmp_path / CHECKPOINT_DIR / "step-0000000192.pt"
    assert str(info.value) == f"cannot write {target}: {DISK_FULL}"
    names = [p.name for p in assert_checkpoints_load(tmp_path, cfg)]
    assert names == ["step-0000000064.pt", "step-0000000128.pt"]
    assert not (tmp_path / LOCK_FILE).exists()


def test_a_failing_summary_write_names_it_and_leaves_the_last_checkpoint(tmp_path, monkeypatch):
    cfg = compose_config(SHORT_RUN)
    write = Path.write_text

    def summary_fails(self, *args, **kwargs):
        if self.name.startswith(".summary.json."):
            disk_full_after_a_partial_write(self)
        return write(self, *args, **kwargs)

    monkeypatch.setattr(Path, "write_text", summary_fails)
    with pytest.raises(StorageError, match=f"^cannot write {tmp_path / 'summary.json'}: "):
        train(cfg, tmp_path)
    assert not (tmp_path / "summary.json").exists()  # no half file under the name
    assert "step-0000000064.pt" in [p.name for p in assert_checkpoints_load(tmp_path, cfg)]


def test_a_failed_rewrite_keeps_the_old_file_whole(tmp_path, monkeypatch):
    target = tmp_path / "summary.json"
    target.write_text('{"frames": 64}\n')
    monkeypatch.setattr(
        Path, "write_text", lambda self, *a, **k: disk_full_after_a_partial_write(self)
    )
    with pytest.raises(StorageError, match=re.escape(f"cannot write {target}: {DISK_FULL}")):
        write_text(target, '{"frames": 128}\n')
    assert target.read_bytes() == b'{"frames": 64}\n'
    assert [p.name for p in tmp_path.iterdir()] == ["summary.json"]


@contextlib.contextmanager
def read_only(directory: Path) -> Iterator[str]:
    """``directory`` refuses new files; yields how. File modes do not stop root:
    as root the directory is made immutable (``chattr +i``) instead."""
    if os.geteuid() != 0:
        directory.chmod(0o555)
        try:
            yield "chmod 0555"
        finally:
            directory.chmod(0o755)
        return
    if shutil.which("chattr") is None:
        pytest.skip("running as root without chattr: no way to make a directory read-only")
    made = subprocess.run(["chattr", "+i", str(directory)], capture_output=True, text=True)
    if made.returncode != 0:
        pytest.skip(f"running as root and chattr +i fails here: {made.stderr.strip()}")
    try:
        yield "chattr +i"
    finally:
        subprocess.run(["chattr", "-i", str(directory)], check=True)


def test_a_read_only_checkpoint_dir_stops_the_resumed_run_in_one_line(tmp_path):
    run_dir = tmp_path / "run"
    cfg = compose_config(SHORT_RUN)
    train(cfg, run_dir)
    checkpoints = run_dir / CHECKPOINT_DIR
    before = {p.name: p.read_bytes() for p in checkpoints.iterdir()}
    with read_only(checkpoints):
        with pytest.raises(OSError):  # the directory really refuses a new file
            (checkpoints / "probe").write_text("")
        result = run_module(
            "circle_agent.train",
            [f"resume={run_dir}", "collector.total_frames=128"],
            REPO_ROOT,
            timeout=600,
        )
        after = {p.name: p.read_bytes() for p in checkpoints.iterdir()}
    assert result.returncode == 1, result.stderr[-3000:]
    assert "Traceback" not in result.stderr
    last = result.stderr.strip().splitlines()[-1]
    denied = os.strerror(errno.EACCES) + "|" + os.strerror(errno.EPERM)
    assert re.fullmatch(
        rf"error: cannot write {re.escape(str(checkpoints))}/\S+: ({denied})", last
    ), result.stderr[-2000:]
    assert after == before
    assert_checkpoints_load(run_dir, cfg)
    assert not (run_dir / LOCK_FILE).exists()
