"""The talk's picture of a maze's Q table: V = max_a Q on the grid with barriers
and targets (the annotated table itself is the task's, ``tasks/maze/pictures.py``)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch
from matplotlib.patheffects import withStroke

from circle_agent.common.plots import plt, save_figure
from circle_agent.tasks.maze.layouts import MazeLayout


def plot_state_values(layout: MazeLayout, q: torch.Tensor, path: Path) -> Path:
    """V = max_a Q on the grid; barriers hatched, targets and start marked."""
    values = q.max(0).values.reshape(layout.height, layout.width).numpy()
    masked = np.ma.masked_array(values, mask=np.zeros_like(values, dtype=bool))
    for x, y in layout.barriers:
        masked.mask[y, x] = True
    fig, ax = plt.subplots(figsize=(1.1 * layout.width + 1.5, 1.1 * layout.height + 0.8), dpi=110)
    image = ax.imshow(masked, cmap="inferno", vmin=0)
    for y in range(layout.height):
        for x in range(layout.width):
            cell = (x, y)
            if cell in layout.barriers:
                ax.add_patch(plt.Rectangle((x - 0.5, y - 0.5), 1, 1, facecolor="0.55", hatch="//"))
                continue
            if cell in layout.targets:
                ax.add_patch(plt.Rectangle((x - 0.5, y - 0.5), 1, 1, facecolor="tab:green"))
            label = "target" if cell in layout.targets else f"{values[y, x]:.2f}"
            label = "start\n" + label if cell == layout.start else label
            outline = [withStroke(linewidth=2, foreground="black")]
            ax.text(
                x,
                y,
                label,
                ha="center",
                va="center",
                fontsize=8,
                color="white",
                path_effects=outline,
            )
    ax.set_xticks(range(layout.width))
    ax.set_yticks(range(layout.height))
    targets = ", ".join(f"({x}, {y})" for x, y in layout.targets)
    ax.set_title(f"V = max Q, targets {targets}", fontsize=9)
    fig.colorbar(image, ax=ax)
    return save_figure(fig, path)
