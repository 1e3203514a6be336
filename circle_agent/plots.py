"""Figures written into run directories. Arrays in, PNG files out.

Uses Matplotlib's non-interactive Agg backend, so nothing needs a display.
"""

from __future__ import annotations

import textwrap
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np


def plot_trajectory(
    positions: np.ndarray,
    path: str | Path,
    *,
    radius: float,
    arena_half_width: float,
    title: str = "",
    window_start: int | None = None,
) -> Path:
    """The robot's path ``[T, 2]`` with the target circle, on equal axes.

    Steps before ``window_start`` (excluded from the metrics) are drawn
    lighter. Returns the written path.
    """
    positions = np.asarray(positions)
    fig, ax = plt.subplots(figsize=(5.2, 5.2), dpi=110)
    angle = np.linspace(0, 2 * np.pi, 361)
    ax.plot(
        radius * np.cos(angle),
        radius * np.sin(angle),
        "--",
        color="tab:green",
        lw=1.2,
        label=f"target r = {radius:g} m",
    )
    start = 0 if window_start is None else min(window_start, len(positions))
    if start > 0:
        ax.plot(*positions[: start + 1].T, color="tab:blue", alpha=0.35, lw=1.0)
    ax.plot(*positions[start:].T, color="tab:blue", lw=1.2, label="greedy rollout")
    ax.plot(*positions[0], "o", color="black", ms=4, label="start")
    half = arena_half_width
    ax.plot(
        [-half, half, half, -half, -half], [-half, -half, half, half, -half], color="0.6", lw=0.8
    )
    extent = max(radius * 1.6, float(np.abs(positions).max()) * 1.1 if len(positions) else 0)
    extent = min(extent, half * 1.05)
    ax.set_xlim(-extent, extent)
    ax.set_ylim(-extent, extent)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.grid(alpha=0.3)
    ax.legend(loc="upper right", fontsize=8)
    if title:
        ax.set_title(textwrap.fill(title, 60), fontsize=9)
    return save_figure(fig, path)


def save_figure(fig: plt.Figure, path: str | Path) -> Path:
    """Write ``fig`` to ``path`` (folders made as needed) and close it."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path
