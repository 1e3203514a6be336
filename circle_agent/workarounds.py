"""Work-arounds for per-call costs of the pinned libraries on the training hot path."""

from __future__ import annotations

import importlib.util
import sys


def skip_missing_pandas_probe() -> bool:
    """Mark pandas as not importable when it is not installed; returns whether it did.

    tensordict 0.14.3's ``TensorDict.from_any``, which ``TensorDictModule``
    runs on every output tensor of every call, asks
    ``importlib.util.find_spec("pandas")`` each time. Without pandas that is
    a fresh search of ``sys.path`` per call: about 0.12 ms here, three per
    DQN loss forward (a fifth of it) and one per policy step of the collector.
    A ``None`` entry in ``sys.modules`` is Python's own marker for "cannot be
    imported": ``find_spec`` then answers at once and ``import pandas`` still
    raises ``ImportError``, as it would without the entry. Where pandas is
    installed nothing changes.
    """
    if "pandas" in sys.modules or importlib.util.find_spec("pandas") is not None:
        return False
    sys.modules["pandas"] = None
    return True
