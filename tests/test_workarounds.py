"""Work-arounds for per-call costs of the pinned libraries."""

from __future__ import annotations

import importlib.machinery
import importlib.util
import sys

import pytest
import torch
from tensordict import TensorDict

import circle_agent  # noqa: F401  (applies the work-arounds)
from circle_agent.workarounds import skip_missing_pandas_probe


def test_tensordict_outputs_no_longer_search_sys_path_for_pandas(monkeypatch):
    if sys.modules.get("pandas", "absent") is not None:
        pytest.skip("pandas is installed here: nothing to work around")
    searches = []

    def counting_find_spec(name, *args, **kwargs):
        searches.append(name)
        return None

    monkeypatch.setattr(importlib.machinery.PathFinder, "find_spec", counting_find_spec)
    assert importlib.util.find_spec("pandas") is None
    TensorDict.from_any(torch.zeros(3))
    assert "pandas" not in searches
    with pytest.raises(ImportError):
        import pandas  # noqa: F401


def test_missing_pandas_is_marked_once(monkeypatch):
    monkeypatch.delitem(sys.modules, "pandas", raising=False)
    monkeypatch.setattr(importlib.util, "find_spec", lambda name: None)  # nowhere to be found
    assert skip_missing_pandas_probe() is True
    assert sys.modules["pandas"] is None
    assert skip_missing_pandas_probe() is False


def test_installed_pandas_is_left_alone(monkeypatch):
    monkeypatch.delitem(sys.modules, "pandas", raising=False)
    monkeypatch.setattr(importlib.util, "find_spec", lambda name: object())  # "installed"
    assert skip_missing_pandas_probe() is False
    assert "pandas" not in sys.modules
