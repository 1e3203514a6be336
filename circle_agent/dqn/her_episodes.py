"""Each robot's episodes in its ring of stored steps, and the steps hindsight goals come from.

The hindsight buffer (:mod:`circle_agent.dqn.her`) keeps each robot's steps in
a ring of ``ring`` rows: step ``tau`` (counted per robot from the first one
written) lives in row ``tau % ring`` until it is overwritten. Seen in time
order, from the oldest stored step (position 0) to the newest, a robot's
episode is a contiguous run of steps ended by ``("next", "done")``; the run
that reaches the newest step is the episode still being collected, the one
that starts at position 0 may have lost its first steps.
"""

from __future__ import annotations

from typing import Any

import torch
from torchrl.data import HindsightStrategy

RUNNING = torch.iinfo(torch.long).max
"""Last step of an episode that has not ended yet."""


class RobotEpisodes:
    """Which episode each ring row of each robot holds, and where those episodes start and end.

    Episodes are numbered per robot. A table of ``ring + 1`` entries per robot
    keeps the first and last ``tau`` of an episode: no more episodes than that
    can have steps in a ring of ``ring`` rows (the newest may have none yet).
    Kept up to date as steps are written, O(steps written), so that neither
    writing nor sampling reads the whole ring.
    """

    def __init__(self, num_robots: int, ring: int) -> None:
        self.ring = ring
        self.written = 0  # steps written per robot
        self.episode = torch.zeros(num_robots, ring, dtype=torch.long)
        self.start = torch.zeros(num_robots, ring + 1, dtype=torch.long)
        self.end = torch.full((num_robots, ring + 1), RUNNING, dtype=torch.long)
        self.ended = torch.zeros(num_robots, dtype=torch.long)  # episodes ended per robot

    @property
    def stored(self) -> int:
        """Steps each robot has in its ring."""
        return min(self.written, self.ring)

    @property
    def first(self) -> int:
        """``tau`` of each robot's oldest stored step."""
        return max(self.written - self.ring, 0)

    def record(self, done: torch.Tensor) -> torch.Tensor:
        """Account for the next ``T`` steps of every robot; ``done``: ``[N, T]``. Their rows."""
        tau = self.written + torch.arange(done.shape[-1])
        rows = tau % self.ring
        done = done.bool()
        # Episode number of each step: those ended before it, in earlier batches and this one.
        number = self.ended.unsqueeze(-1) + done.long().cumsum(-1) - done.long()
        self.episode[:, rows] = number
        robot, step = done.nonzero(as_tuple=True)
        ending, last = number[robot, step], tau[step]
        size = self.ring + 1
        self.start[robot, (ending + 1) % size] = last + 1
        self.end[robot, (ending + 1) % size] = RUNNING
        self.end[robot, ending % size] = last
        self.ended += done.sum(-1)
        self.written += done.shape[-1]
        return rows

    def close_running(self) -> None:
        """End every robot's running episode at its last written step, as if it had been
        ``done`` there (a robot whose running episode has no step yet is left alone)."""
        size = self.ring + 1
        robot = torch.arange(len(self.ended))
        running = self.ended % size
        last = self.written - 1
        open_ = self.start[robot, running] <= last
        robot, ending = robot[open_], self.ended[open_]
        self.end[robot, ending % size] = last
        self.start[robot, (ending + 1) % size] = last + 1
        self.end[robot, (ending + 1) % size] = RUNNING
        self.ended[robot] += 1

    def locate(
        self, robot: torch.Tensor, row: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """Time-order positions of the steps in ``row`` of ``robot``'s ring, and of their
        episodes' first and last stored steps."""
        first = self.first
        entry = self.episode[robot, row] % (self.ring + 1)
        start = self.start[robot, entry].clamp(min=first) - first
        end = self.end[robot, entry].clamp(max=self.written - 1) - first
        return (row - first) % self.ring, start, end

    def row(self, position: torch.Tensor) -> torch.Tensor:
        """Ring rows of the steps at time-order ``position``."""
        return (position + self.first) % self.ring

    def state_dict(self) -> dict[str, Any]:
        return {
            "written": self.written,
            "episode": self.episode.clone(),
            "start": self.start.clone(),
            "end": self.end.clone(),
            "ended": self.ended.clone(),
        }

    def load_state_dict(self, state_dict: dict[str, Any]) -> None:
        if state_dict["episode"].shape != self.episode.shape:
            raise ValueError(
                f"state_dict: episodes of shape {tuple(state_dict['episode'].shape)} do not "
                f"fit [num_robots, steps_per_robot] = {list(self.episode.shape)}"
            )
        self.written = int(state_dict["written"])
        for name in ("episode", "start", "end", "ended"):
            getattr(self, name).copy_(state_dict[name])


def goal_steps(
    strategy: HindsightStrategy,
    step: torch.Tensor,
    start: torch.Tensor,
    end: torch.Tensor,
    stored: int,
) -> torch.Tensor:
    """The step, in the same robot's time order, whose achieved goal relabels each ``step``.

    ``step``, ``start``, ``end``: time-order positions of the relabelled
    transitions and of their episodes' first and last steps; ``stored``: how
    many steps each robot has. ``future``: a step from ``step`` to ``end`` (the step itself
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
