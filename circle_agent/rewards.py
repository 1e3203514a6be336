"""Circle rewards: pure, vectorised functions of the robot's planar position.

Every reward in the project is a :class:`CircleReward`: it maps positions of
shape ``[..., 2]`` (metres, world frame) to rewards of shape ``[...]``. The
formulas use only arithmetic, ``abs``, ``sum`` and ``clip``, so the same object
serves the dm_control task (one NumPy position per step) and the TorchRL reward
transform (batched torch tensors): a variant is defined once.

The variants come from the report's Sec. 2.2 and Fig. 3: with ``e = |R - r|``
the distance from the target circle of radius ``R`` and ``r = |(x, y)|``,
the reward is ``1 / e``, capped so that it stays finite on the circle, and
optionally set to zero where it falls below a floor.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TypeVar

import numpy as np
import torch

Array = TypeVar("Array", np.ndarray, torch.Tensor)


def distance_from_origin(position: Array) -> Array:
    """Distance ``r`` of each planar position ``[..., 2]`` from the origin."""
    return (position**2).sum(-1) ** 0.5


def radius_error(position: Array, radius: float) -> Array:
    """Distance ``e = |R - r|`` of each position from the circle of radius ``R``."""
    return abs(distance_from_origin(position) - radius)


@dataclass(frozen=True)
class CircleReward:
    """Base of all circle rewards; ``radius`` is the target circle's radius (m)."""

    radius: float

    def __call__(self, position: Array) -> Array:
        """Reward of being at ``position`` (shape ``[..., 2]``) -> shape ``[...]``."""
        raise NotImplementedError

    def of_distance(self, distance: torch.Tensor) -> torch.Tensor:
        """Reward as a function of the distance from the origin (for plots)."""
        return self(torch.stack([distance, torch.zeros_like(distance)], dim=-1))


@dataclass(frozen=True)
class InverseErrorReward(CircleReward):
    """``min(1 / e, cap)``, and 0 where that is below ``floor`` (report Fig. 3).

    ``cap=10, floor=0`` is Fig. 3a, ``cap=2, floor=0.3`` is Fig. 3c (the
    report's final choice); Fig. 3b is the same family with another cap.
    """

    cap: float = 10.0
    floor: float = 0.0

    def __call__(self, position: Array) -> Array:
        # min(1/e, cap) == 1 / max(e, 1/cap): finite on the ring, no 1/0.
        reward = 1.0 / radius_error(position, self.radius).clip(min=1.0 / self.cap)
        if self.floor > 0:
            reward = reward * (reward >= self.floor)
        return reward
