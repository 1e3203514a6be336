"""Work-arounds for per-call costs of the pinned libraries, applied around training only."""

from __future__ import annotations

import importlib.machinery
import importlib.util
import subprocess
import sys

import pytest
import torch
from tensordict import TensorDict

from circle_agent.run.workarounds import pandas_probe_skipped, ray_left_out
from tests.conftest import REPO_ROOT, TINY_RUN, run_module


def test_tensordict_outputs_do_not_search_sys_path_for_pandas_while_training(monkeypatch):
    monkeypatch.delitem(sys.modules, "pandas", raising=False)
    searches = []

    def counting_find_spec(name, *args, **kwargs):
        searches.append(name)
        return None

    monkeypatch.setattr(importlib.machinery.PathFinder, "find_spec", counting_find_spec)
    with pandas_probe_skipped() as marked:
        assert marked
        assert importlib.util.find_spec("pandas") is None
        TensorDict.from_any(torch.zeros(3))
        with pytest.raises(ImportError):
            import pandas  # noqa: F401
    assert "pandas" not in searches
    assert "pandas" not in sys.modules  # the marker is gone again


def test_pandas_imported_before_is_left_alone(monkeypatch):
    stand_in = type(sys)("pandas")
    monkeypatch.setitem(sys.modules, "pandas", stand_in)
    with pandas_probe_skipped() as marked:
        assert not marked
        assert sys.modules["pandas"] is stand_in
    assert sys.modules["pandas"] is stand_in


def test_import_circle_agent_changes_nothing():
    """No side effects on import: no pandas marker, no heavy modules loaded."""
    script = (
        "import sys\n"
        "before = set(sys.modules)\n"
        "import circle_agent\n"
        "new = set(sys.modules) - before\n"
        "assert 'pandas' not in sys.modules, 'pandas marked'\n"
        "assert not {'torch', 'torchrl', 'dm_control', 'hydra'} & new, sorted(new)\n"
    )
    result = subprocess.run(
        [sys.executable, "-c", script], cwd=REPO_ROOT, capture_output=True, text=True
    )
    assert result.returncode == 0, result.stderr


def run_script(script: str) -> None:
    result = subprocess.run(
        [sys.executable, "-c", script], cwd=REPO_ROOT, capture_output=True, text=True
    )
    assert result.returncode == 0, result.stderr[-3000:]


def test_wandb_applies_launch_inputs_only_where_some_could_be_staged():
    run_script(
        "from wandb.sdk import wandb_run\n"
        "applied = []\n"
        "wandb_run.Run._detect_and_apply_job_inputs = lambda run: applied.append(run)\n"
        "from circle_agent.run.workarounds import wandb_launch_inputs_read_only_when_staged\n"
        "wandb_launch_inputs_read_only_when_staged()\n"
        "wandb_launch_inputs_read_only_when_staged()  # once is enough\n"
        "wandb_run.Run._detect_and_apply_job_inputs('a run')\n"
        "assert applied == [], applied\n"
        "import wandb.sdk.launch.inputs.internal  # where inputs are staged\n"
        "wandb_run.Run._detect_and_apply_job_inputs('another run')\n"
        "assert applied == ['another run'], applied\n"
    )


def test_an_offline_wandb_run_starts_without_wandb_launch(tmp_path):
    run_script(
        "import sys\n"
        "from circle_agent.run.loggers import close_logger, make_logger\n"
        "from tests.conftest import compose_config\n"
        "cfg = compose_config(['logger=wandb'])\n"
        f"logger = make_logger(cfg.logger, {str(tmp_path)!r}, 'run', run_id=None, config={{}})\n"
        "assert logger.experiment is not None\n"
        "launch = [m for m in sys.modules if m.startswith('wandb.sdk.launch')]\n"
        "close_logger(logger)\n"
        "assert not launch, launch\n"
    )
    assert list((tmp_path / "wandb").glob("offline-run-*"))


def test_ray_is_left_out_only_when_asked_and_comes_back_after(monkeypatch):
    monkeypatch.delitem(sys.modules, "ray", raising=False)
    with ray_left_out(False) as marked:
        assert not marked and "ray" not in sys.modules
    with ray_left_out(True) as marked:
        assert marked
        assert importlib.util.find_spec("ray") is None  # what torchrl asks at import
        with pytest.raises(ImportError):
            import ray  # noqa: F401
    assert "ray" not in sys.modules  # the marker is gone again


def test_ray_imported_before_is_left_alone(monkeypatch):
    stand_in = type(sys)("ray")
    monkeypatch.setitem(sys.modules, "ray", stand_in)
    with ray_left_out(True) as marked:
        assert not marked
        assert sys.modules["ray"] is stand_in


def imported(result) -> set[str]:
    """The modules a ``PYTHONPROFILEIMPORTTIME=1`` process imported (from its stderr)."""
    lines = (line.split("|")[-1].strip() for line in result.stderr.splitlines())
    return {name for name in lines if name and " " not in name}


def test_a_single_run_without_the_ray_collector_leaves_ray_out(tmp_path):
    """torchrl imports Ray wherever it is installed; a train process whose one run
    collects without it leaves it out (``tests/run/test_ray.py`` trains with Ray's
    collector through the same command)."""
    args = [*TINY_RUN, "logger=none", f"hydra.run.dir={tmp_path / 'run'}"]
    result = run_module("circle_agent.train", args, REPO_ROOT, env={"PYTHONPROFILEIMPORTTIME": "1"})
    assert result.returncode == 0, result.stderr[-2000:]
    modules = imported(result)
    assert {"torchrl", "torchrl.collectors", "torchrl.data"} <= modules
    # torchrl's tries of ``import ray`` are listed too; Ray's own modules load only if one
    # of them succeeds (``ray._raylet`` among the first).
    assert not [name for name in modules if name.startswith("ray.")]
