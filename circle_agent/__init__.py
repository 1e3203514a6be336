"""circle_agent: DQN teaches a simulated TurtleBot to drive in a circle.

``circle_agent.load_policy(path) -> (policy, cfg)`` returns a trained greedy
policy; see ``circle_agent.run.checkpoint_reader``. Importing the package registers
the Gymnasium id ``circle_agent/TurtleBotCircle-v0`` (``tasks/gym_ids.py``:
at once if Gymnasium is loaded, else when it is) and loads nothing else:
submodules are imported when used, and the wings (``tasks``, ``dqn``,
``run``, ``reporting``) are described in ``docs/architecture.md``.
"""

from __future__ import annotations

from typing import Any

from circle_agent.tasks.gym_ids import register_when_gymnasium_loads

__all__ = ["load_policy"]


def __getattr__(name: str) -> Any:
    if name == "load_policy":
        from circle_agent.run.checkpoint_reader import load_policy

        return load_policy
    raise AttributeError(f"module 'circle_agent' has no attribute {name!r}")


register_when_gymnasium_loads()
