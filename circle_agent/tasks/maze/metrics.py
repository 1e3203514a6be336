"""What a greedy maze rollout says: did it reach a target by the shortest route?"""

from __future__ import annotations

from collections import deque
from dataclasses import asdict, dataclass

import torch
from tensordict import TensorDict
from tensordict.nn import TensorDictModuleBase

from circle_agent.tasks.maze.layouts import MazeLayout


def shortest_steps(layout: MazeLayout) -> int:
    """Fewest moves from the start to reach any target (breadth-first search)."""
    start = layout.state(layout.start)
    queue, depth = deque([start]), {start: 0}
    while queue:
        state = queue.popleft()
        for action in range(len(layout.actions)):
            result = layout.move(state, action)
            if result is None:
                continue
            next_state, _, reached = result
            if reached:
                return depth[state] + 1
            if next_state not in depth:
                depth[next_state] = depth[state] + 1
                queue.append(next_state)
    raise ValueError(f"no target of the {layout.name} maze can be reached from the start")


@dataclass(frozen=True)
class MazeMetrics:
    """A greedy maze rollout; it succeeds when it takes a shortest route to a target."""

    SUCCESS = "optimal"

    steps: int
    reached_target: bool
    shortest_steps: int

    @property
    def success(self) -> bool:
        return self.reached_target and self.steps == self.shortest_steps

    @property
    def score(self) -> float:
        """Higher is better: fewer steps, and reaching a target at all first."""
        return -float(self.steps) - (0.0 if self.reached_target else 1e6)

    def label(self) -> str:
        verdict = "optimal" if self.success else ("reached" if self.reached_target else "lost")
        return f"{verdict} {self.steps}/{self.shortest_steps} steps"

    def as_dict(self) -> dict[str, float | int | bool]:
        return {**asdict(self), "optimal": self.success}


def q_table(q_network: TensorDictModuleBase, layout: MazeLayout) -> torch.Tensor:
    """The network's Q values for every state, ``[n_actions, n_states]`` (like the tabular one)."""
    states = torch.eye(layout.n_states)
    with torch.no_grad():
        values = q_network(TensorDict({"observation": states}, [layout.n_states]))["action_value"]
    return values.T.double()
