"""The package's seams, read from its source: who may import whom, and no mixins in run/."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "circle_agent"


def modules(under: str = "") -> list[Path]:
    return sorted((PACKAGE / under).rglob("*.py"))


def imported(path: Path) -> set[str]:
    """Every module ``path`` imports (``from a import b`` counts ``a`` and ``a.b``)."""
    names: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module)
            names.update(f"{node.module}.{alias.name}" for alias in node.names)
    return names


def name(path: Path) -> str:
    return str(path.relative_to(PACKAGE.parent))


def test_only_tasks_knows_the_turtlebot():
    outside = [path for path in modules() if PACKAGE / "tasks" not in path.parents]
    assert len(outside) > 50
    offenders = {
        name(path): sorted(
            m for m in imported(path) if m.startswith("circle_agent.tasks.turtlebot")
        )
        for path in outside
    }
    assert {path: found for path, found in offenders.items() if found} == {}


@pytest.mark.parametrize("wing", ["dqn", "run", "reporting", "study", "bench"])
def test_tasks_never_import_the_wings_above_them(wing):
    offenders = {
        name(path): sorted(m for m in imported(path) if m.startswith(f"circle_agent.{wing}"))
        for path in modules("tasks")
    }
    assert {path: found for path, found in offenders.items() if found} == {}


def test_no_mixin_in_run():
    """A class of run/ has one base at most: side concerns are hooks it is given, not
    classes mixed into the trainer."""
    mixed = []
    for path in modules("run"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ClassDef) and len(node.bases) > 1:
                mixed.append(f"{name(path)}:{node.name}")
    assert mixed == []


def test_the_trainer_takes_its_side_concerns_as_hooks():
    from circle_agent.run.hooks import Hook
    from circle_agent.run.trainer import Trainer

    assert Trainer.__bases__ == (object,)
    hook_classes = {
        "circle_agent.run.evaluations": "Evaluations",
        "circle_agent.run.loggers": "RunLog",
        "circle_agent.run.checkpoint": "CheckpointHook",
        "circle_agent.run.hooks": "ProgressBar",
    }
    import importlib

    for module, cls in hook_classes.items():
        assert issubclass(getattr(importlib.import_module(module), cls), Hook), cls
