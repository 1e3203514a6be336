"""SIGINT and SIGTERM caught for the length of a ``with`` block, then given back."""

from __future__ import annotations

import signal
from typing import Any

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)


class CaughtStopSignals:
    """Remembers the last SIGINT/SIGTERM (``signal``, ``None`` until one comes) instead of
    stopping the process; the handlers before the block are restored after it.

    Subclasses act on a signal in :meth:`_handle` (and call this one).
    """

    def __init__(self) -> None:
        self.signal: int | None = None
        self._previous: dict[int, Any] = {}

    def __enter__(self) -> CaughtStopSignals:
        for signum in STOP_SIGNALS:
            self._previous[signum] = signal.signal(signum, self._handle)
        return self

    def _handle(self, signum: int, frame: Any) -> None:
        self.signal = signum

    def __exit__(self, *exc: object) -> None:
        for signum, handler in self._previous.items():
            signal.signal(signum, handler)
