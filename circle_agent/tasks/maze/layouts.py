"""Maze layouts and their deterministic transition model.

A layout is a grid of ``width x height`` cells (``height == 1`` for the 1-D
maze). State ``s = x + width * y``; actions are unit moves. Moving into a wall
or out of the grid is not a move at all (the talk's learner skips such
actions, and the walker does not take them). Moving into a target pays reward
1 and ends the episode: as in the talk's code, a target is never entered, so
no value is ever learned for it and ``Q(target, .) = 0``.

The 1-D maze is the talk's: cells 0..5, the target at 5, actions left (-1)
and right (+1). The 2-D maze follows the talk's description of its 5 x 5 map
(the map itself is a picture that the text does not carry): start top-left,
target bottom-left, a barrier right of the start so that the only useful
first move is down, one short route and one long way round, and a cell (2, 2)
from which the bottom-left and bottom-right corners are equally far while
(2, 0) is farther than the first target.
"""

from __future__ import annotations

from dataclasses import dataclass, field

# Actions as (dx, dy); y grows downwards (row 0 is the top of the picture).
ACTIONS_1D = {"left": (-1, 0), "right": (1, 0)}
ACTIONS_2D = {"right": (1, 0), "down": (0, 1), "left": (-1, 0), "up": (0, -1)}

_MAP_2D = (
    "S#...",
    ".###.",
    ".....",
    "##.#.",
    "T....",
)
"""The 5 x 5 maze, row 0 at the top: S start, T target, # barrier."""


@dataclass(frozen=True)
class MazeLayout:
    """Grid, barriers, targets, start and moves of one maze."""

    name: str
    width: int
    height: int
    actions: dict[str, tuple[int, int]]
    start: tuple[int, int]
    targets: tuple[tuple[int, int], ...]
    barriers: frozenset[tuple[int, int]] = field(default_factory=frozenset)

    @property
    def n_states(self) -> int:
        return self.width * self.height

    @property
    def action_names(self) -> list[str]:
        return list(self.actions)

    def state(self, cell: tuple[int, int]) -> int:
        return cell[0] + self.width * cell[1]

    def cell(self, state: int) -> tuple[int, int]:
        return state % self.width, state // self.width

    def is_free(self, cell: tuple[int, int]) -> bool:
        x, y = cell
        inside = 0 <= x < self.width and 0 <= y < self.height
        return inside and cell not in self.barriers

    def move(self, state: int, action: int) -> tuple[int, float, bool] | None:
        """``(next_state, reward, reached_target)``, or ``None`` if the move is blocked.

        Reaching a target leaves the walker where it was (targets are never
        entered) and ends the episode.
        """
        x, y = self.cell(state)
        dx, dy = list(self.actions.values())[action]
        goal = (x + dx, y + dy)
        if not self.is_free(goal):
            return None
        if goal in self.targets:
            return state, 1.0, True
        return self.state(goal), 0.0, False

    def walkable_states(self) -> list[int]:
        """States a walker can stand on: free cells that are not targets."""
        return [
            self.state((x, y))
            for y in range(self.height)
            for x in range(self.width)
            if self.is_free((x, y)) and (x, y) not in self.targets
        ]


MAZE_1D = MazeLayout(
    name="1d", width=6, height=1, actions=ACTIONS_1D, start=(3, 0), targets=((5, 0),)
)
MAZE_2D = MazeLayout(
    name="2d",
    width=5,
    height=5,
    actions=ACTIONS_2D,
    start=next((x, y) for y, row in enumerate(_MAP_2D) for x, c in enumerate(row) if c == "S"),
    targets=tuple((x, y) for y, row in enumerate(_MAP_2D) for x, c in enumerate(row) if c == "T"),
    barriers=frozenset(
        (x, y) for y, row in enumerate(_MAP_2D) for x, c in enumerate(row) if c == "#"
    ),
)
LAYOUTS = {"1d": MAZE_1D, "2d": MAZE_2D}


def make_layout(name: str, targets: list[list[int]] | None = None) -> MazeLayout:
    """Layout ``name`` (``1d`` or ``2d``), optionally with other ``targets`` [[x, y], ...]."""
    if name not in LAYOUTS:
        raise ValueError(f"maze.layout must be one of {sorted(LAYOUTS)} (got {name!r})")
    layout = LAYOUTS[name]
    if not targets:
        return layout
    cells = tuple((int(t[0]), int(t[1]) if len(t) > 1 else 0) for t in targets)
    for cell in cells:
        if not layout.is_free(cell) or cell == layout.start:
            raise ValueError(f"maze.targets: {list(cell)} is not a free cell of the {name} maze")
    return MazeLayout(
        name=name,
        width=layout.width,
        height=layout.height,
        actions=layout.actions,
        start=layout.start,
        targets=cells,
        barriers=layout.barriers,
    )
