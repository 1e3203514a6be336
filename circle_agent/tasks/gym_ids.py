"""The Gymnasium ids of the tasks, registered when ``circle_agent`` is imported.

``import circle_agent`` must stay light (no torch, dm_control or MuJoCo), and
importing Gymnasium itself takes about a second, longer than the whole
package import may. Gymnasium 1.x has no entry-point plugins, so no library
mechanism registers an id before Gymnasium is imported. Hence
:func:`register_when_gymnasium_loads`: if Gymnasium is loaded it registers the
ids now, otherwise a one-shot import hook registers them right after
``gymnasium`` finishes importing, so ``gymnasium.make(id)`` finds them either
way. The entry points are strings: the env's module loads only at ``make``.
"""

from __future__ import annotations

import importlib.abc
import importlib.util
import sys
from typing import Any

GYM_IDS = {
    "circle_agent/TurtleBotCircle-v0": "circle_agent.tasks.turtlebot.gym_env:TurtleBotCircleEnv",
    "circle_agent/TurtleBotGoal-v0": "circle_agent.tasks.turtlebot.gym_goal_env:TurtleBotGoalEnv",
}


def register_ids() -> None:
    """Register every id in :data:`GYM_IDS` with Gymnasium (imports Gymnasium)."""
    import gymnasium

    for env_id, entry_point in GYM_IDS.items():
        if env_id not in gymnasium.registry:
            gymnasium.register(id=env_id, entry_point=entry_point)


class _RegisterAfterImport(importlib.abc.MetaPathFinder, importlib.abc.Loader):
    """Finds ``gymnasium`` with the other finders, runs it, then registers the ids.

    A spec found but never executed (``importlib.util.find_spec`` probes, as
    torchrl makes) leaves the hook in place; it leaves ``sys.meta_path`` once
    Gymnasium has been imported through it.
    """

    def __init__(self) -> None:
        self._finding = False
        self._loaders: dict[str, importlib.abc.Loader] = {}

    def find_spec(self, fullname: str, path: Any = None, target: Any = None):
        if fullname != "gymnasium" or self._finding:
            return None
        self._finding = True
        try:
            spec = importlib.util.find_spec(fullname)  # by the other finders
        finally:
            self._finding = False
        if spec is None or spec.loader is None:
            return spec
        self._loaders[spec.name] = spec.loader
        spec.loader = self
        return spec

    def create_module(self, spec):
        return self._loaders[spec.name].create_module(spec)

    def exec_module(self, module) -> None:
        self._loaders[module.__spec__.name].exec_module(module)
        if self in sys.meta_path:
            sys.meta_path.remove(self)
        register_ids()


def register_when_gymnasium_loads() -> None:
    """Register the ids now if Gymnasium is imported, else as soon as it is."""
    if "gymnasium" in sys.modules:
        register_ids()
    elif not any(isinstance(finder, _RegisterAfterImport) for finder in sys.meta_path):
        sys.meta_path.insert(0, _RegisterAfterImport())
