"""Policy maps (report Figs. 6 and 8): the greedy action's value over a grid of positions.

The task turns each position into the policy's observation
(``Task.policy_map_input``; the TurtleBot with ``env.obs=xy_heading`` sees
each position with the heading tangent to the circle, counter-clockwise, the
heading of a robot already going round).
"""

from __future__ import annotations

import numpy as np
import torch
from tensordict import TensorDict
from tensordict.nn import TensorDictModuleBase

from circle_agent.tasks.base import Task


def policy_map(
    q_network: TensorDictModuleBase, task: Task, resolution: int, extent: float
) -> tuple[np.ndarray, str] | None:
    """Greedy action value ``[resolution, resolution]`` over ``[-extent, extent]^2``
    (rows: y; e.g. omega) and the task's note on the observation; ``None`` for a
    task without a plane to map."""
    axis = torch.linspace(-extent, extent, resolution)
    y, x = torch.meshgrid(axis, axis, indexing="ij")
    positions = torch.stack([x, y], dim=-1).reshape(-1, 2)
    made = task.policy_map_input(positions)
    if made is None or task.action_values is None:
        return None
    observation, note = made
    with torch.no_grad():
        action = q_network(TensorDict({"observation": observation}, [len(observation)]))["action"]
    return task.action_values[action].reshape(resolution, resolution).numpy(), note
