"""Writes into a run dir that never leave half a file, and one error that names the file.

:func:`publish` writes a staging file beside the target, fsyncs it, renames
it over the target and fsyncs the folder: a reader sees the old file or the
new one, never half of one. A failing write (disk full, permission denied,
a read-only dir) leaves the old file as it was and raises
:class:`StorageError`, which names the target, not the staging file.
"""

from __future__ import annotations

import contextlib
import os
import uuid
from collections.abc import Callable
from pathlib import Path


class StorageError(OSError):
    """A file of the run could not be written; ``str()`` is one line naming it."""

    def __init__(self, target: Path, error: OSError):
        self.reason = error.strerror or str(error) or type(error).__name__
        super().__init__(error.errno, f"cannot write {target}: {self.reason}")
        self.target = Path(target)

    def __reduce__(self):  # pickled: a forked evaluation sends it to the trainer
        return type(self), (self.target, OSError(self.errno, self.reason)), self.__dict__

    def __str__(self) -> str:
        return self.strerror


def _fsync(path: Path) -> None:
    descriptor = os.open(path, os.O_RDONLY)
    try:
        os.fsync(descriptor)
    finally:
        os.close(descriptor)


def publish(target: Path, write: Callable[[Path], object], durable: bool = True) -> Path:
    """``write`` a staging file, fsync it, rename it to ``target``, fsync the folder.

    ``durable=False`` skips the fsyncs: the rename still keeps readers from
    half a file, and the file survives the process being killed, though not
    a power cut."""
    target = Path(target)
    staging = target.with_name(f".{target.name}.{uuid.uuid4().hex}.tmp")
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        try:
            write(staging)
            if durable:
                _fsync(staging)
            os.replace(staging, target)
        finally:
            with contextlib.suppress(OSError):  # the write's own error is the one to report
                staging.unlink(missing_ok=True)
        if durable:
            _fsync(target.parent)
    except StorageError:
        raise
    except OSError as error:
        raise StorageError(target, error) from error
    return target


def write_text(target: Path, text: str, durable: bool = True) -> Path:
    """``target`` holds ``text`` (atomically, see :func:`publish`)."""
    return publish(target, lambda staging: staging.write_text(text), durable)
