"""Policy maps (report Figs. 6 and 8): the greedy omega over a grid of positions.

With ``env.obs=xy_heading`` a position alone does not fix the input; the map
then shows each position with the heading tangent to the circle
(counter-clockwise), the heading of a robot already going round.
"""

from __future__ import annotations

import numpy as np
import torch
from omegaconf import DictConfig
from tensordict import TensorDict
from tensordict.nn import TensorDictModuleBase

from circle_agent.envs.transforms import omega_grid


def policy_map(
    q_network: TensorDictModuleBase, cfg: DictConfig, resolution: int, extent: float
) -> np.ndarray:
    """Greedy omega ``[resolution, resolution]`` over ``[-extent, extent]^2`` (rows: y)."""
    env = cfg.env
    axis = torch.linspace(-extent, extent, resolution)
    y, x = torch.meshgrid(axis, axis, indexing="ij")
    position = torch.stack([x, y], dim=-1).reshape(-1, 2)
    parts = [position / env.position_scale]
    if env.obs.name == "xy_heading":
        r = position.norm(dim=-1, keepdim=True).clamp(min=1e-6)
        tangent = torch.cat([-position[:, 1:2], position[:, 0:1]], dim=-1) / r
        parts.append(tangent)
    observation = torch.cat(parts, dim=-1)
    with torch.no_grad():
        action = q_network(TensorDict({"observation": observation}, [len(observation)]))["action"]
    grid = omega_grid(env.omega_min, env.omega_max, env.n_actions)
    return grid[action].reshape(resolution, resolution).numpy()


def policy_map_title(cfg: DictConfig, when: str) -> str:
    heading = ", heading tangent to the circle" if cfg.env.obs.name == "xy_heading" else ""
    return f"greedy omega {when}{heading}"
