"""The talk's tabular Q-learning: a random walk, and at every position the update
``Q(s, a) <- R(s') + gamma * max_a' Q(s', a')`` for every possible move ``a``.

As in the talk's code: moves out of the maze (or into a barrier) are skipped,
the walker never enters a target, so a target's Q stays 0, and the table has
one row per action and one column per state.
"""

from __future__ import annotations

import random

import torch

from circle_agent.tasks.maze.layouts import MazeLayout


def learn_q_table(
    layout: MazeLayout, iterations: int, gamma: float = 0.9, seed: int = 0
) -> torch.Tensor:
    """Q table ``[n_actions, n_states]`` after ``iterations`` steps of the random walk."""
    rng = random.Random(seed)
    n_actions = len(layout.actions)
    q = torch.zeros(n_actions, layout.n_states, dtype=torch.float64)
    state = layout.state(layout.start)
    for _ in range(iterations):
        for action in range(n_actions):
            result = layout.move(state, action)
            if result is None:
                continue
            next_state, reward, reached = result
            # A target is terminal: its Q column is never updated and stays 0.
            q[action, state] = reward + (0.0 if reached else gamma * q[:, next_state].max())
        result = layout.move(state, rng.randrange(n_actions))
        if result is not None and not result[2]:
            state = result[0]
    return q


def greedy_path(layout: MazeLayout, q: torch.Tensor, max_steps: int = 100) -> list[int]:
    """States visited from the start following ``argmax_a Q``, up to a target."""
    state = layout.state(layout.start)
    path = [state]
    for _ in range(max_steps):
        result = layout.move(state, int(q[:, state].argmax()))
        if result is None:
            break
        state, _, reached = result
        if reached:
            return path
        path.append(state)
    return path
