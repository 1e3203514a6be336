"""A hand-written circle controller on the policy's own action grid: the reference.

The oracle reads the true state (position and heading) from the policy
observation ``(x / s, y / s, cos heading, sin heading)`` and steers by
feedback: it aims at the circle's counter-clockwise tangent bent toward the
circle by the radial error, and adds the feed-forward turn rate ``v / R`` of
the circle itself::

    alpha   = atan2(y - cy, x - cx)                     polar angle about the centre
    e       = |p - c| - R                               radial error (m)
    heading* = alpha + pi/2 + atan(radial_gain * e)     tangent, bent inward when outside
    omega*  = v / R + heading_gain * wrap(heading* - heading)

and picks the grid omega nearest ``omega*``. It is an ``nn.Module`` mapping
observations to one score per action (minus the distance of each grid omega
from ``omega*``), so it runs through exactly the code that evaluates a Q
network: the greedy rollout's ``argmax``, a ``QValueActor``, the policy maps.
It needs the heading in the observation (``env.obs=xy_heading``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch
from torch import nn

READS = ["x", "y", "cos_yaw", "sin_yaw"]
"""The observation the oracle reads: one frame of these entries (``env.obs=xy_heading``)."""


@dataclass(frozen=True)
class OracleGains:
    """Feedback gains of :class:`CircleOracle`."""

    heading_gain: float = 3.0
    """rad/s of turn per rad of heading error."""
    radial_gain: float = 4.0
    """How sharply the aim bends toward the circle, per metre of radial error."""


class CircleOracle(nn.Module):
    """Scores of the ``omegas`` grid for each observation ``[..., 4]`` -> ``[..., n]``."""

    def __init__(
        self,
        omegas: torch.Tensor,
        radius: float,
        linear_speed: float,
        position_scale: float,
        center: tuple[float, float] = (0.0, 0.0),
        gains: OracleGains = OracleGains(),
    ) -> None:
        super().__init__()
        if radius <= 0 or linear_speed <= 0 or position_scale <= 0:
            raise ValueError("CircleOracle needs a positive radius, speed and position scale")
        self.register_buffer("omegas", torch.as_tensor(omegas, dtype=torch.float32).reshape(-1))
        self.radius = float(radius)
        self.feed_forward = float(linear_speed) / self.radius
        self.position_scale = float(position_scale)
        self.center = (float(center[0]), float(center[1]))
        self.gains = gains

    def command(self, observation: torch.Tensor) -> torch.Tensor:
        """The continuous turn rate ``omega*`` the controller asks for, ``[...]``."""
        if observation.shape[-1] != len(READS):
            raise ValueError(
                "the oracle needs observations (x, y, cos, sin) of env.obs=xy_heading, "
                f"got size {observation.shape[-1]}"
            )
        obs = observation.to(torch.float64)
        x = obs[..., 0] * self.position_scale - self.center[0]
        y = obs[..., 1] * self.position_scale - self.center[1]
        heading = torch.atan2(obs[..., 3], obs[..., 2])
        error = torch.sqrt(x**2 + y**2) - self.radius
        aim = torch.atan2(y, x) + math.pi / 2 + torch.atan(self.gains.radial_gain * error)
        turn = torch.remainder(aim - heading + math.pi, 2 * math.pi) - math.pi
        return self.feed_forward + self.gains.heading_gain * turn

    def forward(self, observation: torch.Tensor) -> torch.Tensor:
        omega = self.command(observation).to(torch.float32).unsqueeze(-1)
        return -(self.omegas - omega).abs()
