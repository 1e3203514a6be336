"""The maze task's evaluation picture: its Q table, annotated (actions x states,
like the talk's seaborn heatmap)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from circle_agent.common.plots import plt, save_figure
from circle_agent.tasks.maze.layouts import MazeLayout


def plot_q_table(layout: MazeLayout, q: torch.Tensor, path: Path) -> Path:
    """The Q table ``[n_actions, n_states]`` as an annotated heatmap."""
    values = q.numpy()
    width = max(6.0, 0.55 * layout.n_states + 1.5)
    fig, ax = plt.subplots(figsize=(width, 0.6 * len(layout.actions) + 1.6), dpi=110)
    image = ax.imshow(values, cmap="coolwarm", aspect="auto")
    for (row, column), value in np.ndenumerate(values):
        ax.text(column, row, f"{value:.2f}", ha="center", va="center", fontsize=7)
    ax.set_xticks(range(layout.n_states))
    ax.set_yticks(range(len(layout.actions)), layout.action_names)
    ax.set_xlabel("state (x + width * y)")
    ax.set_title(f"Q table, {layout.name} maze")
    fig.colorbar(image, ax=ax)
    return save_figure(fig, path)
