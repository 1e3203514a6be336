"""circle_agent: DQN teaches a simulated TurtleBot to drive in a circle.

``circle_agent.load_policy(path) -> (policy, cfg)`` returns a trained greedy
policy; see ``circle_agent.checkpoint``. Submodules are imported lazily so
that ``import circle_agent`` stays cheap.
"""

from __future__ import annotations

from typing import Any

from circle_agent.workarounds import skip_missing_pandas_probe

skip_missing_pandas_probe()

__all__ = ["load_policy"]


def __getattr__(name: str) -> Any:
    if name == "load_policy":
        from circle_agent.checkpoint import load_policy

        return load_policy
    raise AttributeError(f"module 'circle_agent' has no attribute {name!r}")
