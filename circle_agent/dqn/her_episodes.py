"""Episode bounds per robot and hindsight goal steps, in a robot's time order.

The hindsight buffer (:mod:`circle_agent.dqn.her`) keeps each robot's
transitions in a ring. Here the ring is seen in time order: row ``v`` of a
``[V, N]`` tensor is the ``v``-th oldest stored step of every robot, row
``V - 1`` the newest. In that order a robot's episode is a contiguous run of
rows ended by ``("next", "done")``; the run that reaches row ``V - 1`` is the
episode still being collected, the run that starts at row 0 one whose first
steps were overwritten.
"""

from __future__ import annotations

import torch
from torchrl.data import HindsightStrategy


def episode_bounds(done: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """First and last row of the episode that holds each step, per robot.

    ``done``: ``[V, N]`` booleans in time order (oldest row first). Returns
    ``start`` and ``end``, both ``[V, N]`` long: an episode ends at its
    ``done`` row, or at the newest row when it is still running; it starts
    after the previous ``done`` row, or at the oldest row.
    """
    steps = done.shape[0]
    row = torch.arange(steps, device=done.device).unsqueeze(-1).expand_as(done)
    last = torch.full_like(row, steps - 1)
    # The nearest done at or after each row: a running minimum from the newest row back.
    end = torch.where(done, row, last).flip(0).cummin(0).values.flip(0)
    # One past the nearest done strictly before each row: a running maximum, shifted a row.
    after_done = torch.where(done, row + 1, torch.zeros_like(row)).cummax(0).values
    start = torch.cat([torch.zeros_like(row[:1]), after_done[:-1]])
    return start, end


def goal_steps(
    strategy: HindsightStrategy,
    step: torch.Tensor,
    start: torch.Tensor,
    end: torch.Tensor,
    stored: int,
) -> torch.Tensor:
    """The row, in the same robot's time order, whose achieved goal relabels each ``step``.

    ``step``, ``start``, ``end``: rows of the relabelled transitions and of
    their episodes' first and last steps; ``stored``: how many rows each
    robot has. ``future``: a step from ``step`` to ``end`` (the step itself
    included: the goal it reached); ``final``: ``end``; ``episode``: a step
    from ``start`` to ``end``; ``random``: any stored step of the robot.
    """
    draw = torch.rand(step.shape, device=step.device)
    if strategy == HindsightStrategy.FUTURE:
        return step + (draw * (end - step + 1)).long().clamp(max=end - step)
    if strategy == HindsightStrategy.FINAL:
        return end.clone()
    if strategy == HindsightStrategy.EPISODE:
        return start + (draw * (end - start + 1)).long().clamp(max=end - start)
    if strategy == HindsightStrategy.RANDOM:
        return (draw * stored).long().clamp(max=stored - 1)
    raise ValueError(f"strategy: unknown hindsight strategy {strategy!r}")
