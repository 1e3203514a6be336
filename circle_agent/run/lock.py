"""``<run dir>/.lock``: a run dir belongs to one training process at a time.

The lock file is created with ``O_CREAT | O_EXCL`` (atomic: of two processes
one creates it, the other gets ``FileExistsError``) and holds the owner's pid,
host and process start time. A second trainer on the same dir, fresh or
resumed, is refused with :class:`RunDirLocked` naming the holder. A lock whose
process is gone from this host (``kill -9``, a crash) is stale: it is taken
over with a warning. The lock is released when the owner leaves the ``with``
block -- the end of the run, an error, or the stop after SIGINT/SIGTERM.

Written here rather than taken from a library: ``fcntl`` locks die with their
descriptor and are not seen across NFS hosts, and neither names its holder;
this file says who holds the dir. Collector workers forked by the trainer
inherit nothing that releases it: only the pid that took the lock removes it.
"""

from __future__ import annotations

import json
import logging
import os
import socket
from pathlib import Path
from types import TracebackType

from circle_agent.run.storage import StorageError

log = logging.getLogger(__name__)

LOCK_FILE = ".lock"


class RunDirLocked(RuntimeError):
    """Another live process holds the run dir; ``str()`` is one line naming it."""


def _proc_stat(pid: int) -> list[str] | None:
    """Fields 3 on of ``/proc/<pid>/stat`` (Linux; ``None`` where there is none)."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    return stat.rsplit(")", 1)[1].split()


def _start_time(pid: int) -> str | None:
    """The process's start time in clock ticks since boot, to tell a reused pid."""
    fields = _proc_stat(pid)
    return fields[19] if fields else None  # field 22


def _alive(pid: int, started: str | None) -> bool:
    """Whether ``pid`` still runs and is the process that took the lock (not a
    zombie, nor a new process given the same pid)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        pass  # another user's live process
    fields = _proc_stat(pid)
    if fields is None:
        return True
    return fields[0] not in ("Z", "X") and (started is None or fields[19] == started)


class RunDirLock:
    """The lock of one run dir, held by this process inside ``with``."""

    def __init__(self, run_dir: Path):
        self.path = Path(run_dir) / LOCK_FILE
        self._owner: int | None = None

    def __enter__(self) -> RunDirLock:
        self.acquire()
        return self

    def __exit__(
        self,
        kind: type[BaseException] | None,
        error: BaseException | None,
        traceback: TracebackType | None,
    ) -> None:
        self.release()

    def acquire(self) -> None:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        for _ in range(2):  # the second try follows the removal of a stale lock
            if self._create():
                return
            holder = self._holder()
            if not self._stale(holder):
                raise self._refusal(holder)
            log.warning("taking over the stale lock %s of %s", self.path, self._describe(holder))
            self.path.unlink(missing_ok=True)
        raise RunDirLocked(f"run dir {self.path.parent}: another process took the lock {self.path}")

    def _create(self) -> bool:
        me = os.getpid()
        record = {"pid": me, "host": socket.gethostname(), "started": _start_time(me)}
        try:
            descriptor = os.open(self.path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
        except FileExistsError:
            return False
        except OSError as error:
            raise StorageError(self.path, error) from error
        with os.fdopen(descriptor, "w") as file:
            file.write(json.dumps(record) + "\n")
        self._owner = me
        return True

    def _holder(self) -> dict:
        try:
            holder = json.loads(self.path.read_text())
        except (OSError, ValueError):
            return {}
        return holder if isinstance(holder, dict) else {}

    @staticmethod
    def _stale(holder: dict) -> bool:
        """Gone from this host. A lock of another host, or one that cannot be read
        (a process between creating and writing it), is never taken over."""
        if holder.get("host") != socket.gethostname() or not isinstance(holder.get("pid"), int):
            return False
        return not _alive(holder["pid"], holder.get("started"))

    @staticmethod
    def _describe(holder: dict) -> str:
        if not holder:
            return "an unknown process (unreadable lock)"
        return f"pid {holder.get('pid')} on host {holder.get('host')}"

    def refuse_if_held(self) -> None:
        """Raise :class:`RunDirLocked` if a live process holds this dir, without taking it
        (free or stale: nothing happens)."""
        if self.path.exists():
            holder = self._holder()
            if not self._stale(holder):
                raise self._refusal(holder)

    def _refusal(self, holder: dict) -> RunDirLocked:
        return RunDirLocked(
            f"run dir {self.path.parent} is in use by {self._describe(holder)} "
            f"(lock file {self.path})"
        )

    def release(self) -> None:
        """Remove the lock if this very process took it (not a forked worker)."""
        if self._owner is None or self._owner != os.getpid():
            return
        self._owner = None
        try:
            self.path.unlink(missing_ok=True)
        except OSError as error:
            log.warning("could not remove the lock %s (%s)", self.path, error.strerror or error)
