"""Drawing primitives: arrays in, PNG files out (run figures, the tasks' pictures,
the dashboard, the talks).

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
    center: tuple[float, float] = (0.0, 0.0),
    more_targets: tuple[tuple[float, float, float], ...] = (),
) -> Path:
    """The robot's path ``[T, 2]`` with the target circle (``radius`` about ``center``)
    and ``more_targets`` ``(radius, cx, cy)`` (e.g. a goal switched to), on equal axes.

    Steps before ``window_start`` (excluded from the metrics) are drawn
    lighter. Returns the written path.
    """
    positions = np.asarray(positions)
    fig, ax = plt.subplots(figsize=(5.2, 5.2), dpi=110)
    angle = np.linspace(0, 2 * np.pi, 361)
    targets = ((radius, *center), *more_targets)
    for index, (r, cx, cy) in enumerate(targets):
        where = f" at ({cx:g}, {cy:g})" if (cx, cy) != (0, 0) else ""
        ax.plot(
            cx + r * np.cos(angle),
            cy + r * np.sin(angle),
            "--",
            color="tab:green" if index == 0 else "tab:red",
            lw=1.2,
            label=f"target r = {r:g} m{where}",
        )
    start = 0 if window_start is None else min(window_start, len(positions))
    if start > 0:
        ax.plot(*positions[: start + 1].T, color="tab:blue", alpha=0.35, lw=1.0)
    ax.plot(*positions[start:].T, color="tab:blue", lw=1.2, label="greedy rollout")
    ax.plot(*positions[0], "o", color="black", ms=4, label="start")
    reach = max(max(abs(cx), abs(cy)) + r * 1.6 for r, cx, cy in targets)
    extent = max(reach, float(np.abs(positions).max()) * 1.1 if len(positions) else 0)
    _arena_axes(ax, arena_half_width, extent, title, legend_size=8)
    # Fixed margins: drawn after every evaluation, and tight_layout would
    # double the time of this picture (it draws the figure once more).
    fig.subplots_adjust(left=0.13, right=0.97, bottom=0.1, top=0.88)
    return save_figure(fig, path, tight=False)


def plot_commanded_circles(
    paths: dict[str, tuple[np.ndarray, tuple[float, float, float], bool]],
    path: str | Path,
    *,
    arena_half_width: float,
    window_start: int = 0,
    title: str = "",
) -> Path:
    """One policy driving several commanded circles: for each name, the path ``[T, 2]``
    (steps from ``window_start`` on) in its own colour beside its circle
    ``(radius, cx, cy)`` drawn dashed, with whether it counted (``circling``)."""
    fig, ax = plt.subplots(figsize=(5.6, 5.6), dpi=110)
    angle = np.linspace(0, 2 * np.pi, 361)
    colours = plt.get_cmap("tab10").colors
    for index, (name, (positions, (r, cx, cy), success)) in enumerate(paths.items()):
        colour = colours[index % len(colours)]
        ax.plot(cx + r * np.cos(angle), cy + r * np.sin(angle), "--", color=colour, lw=1.0)
        start = min(window_start, max(len(positions) - 1, 0))
        mark = "circles" if success else "misses"
        ax.plot(*np.asarray(positions)[start:].T, color=colour, lw=1.1, label=f"{name}: {mark}")
    reach = [max(abs(cx), abs(cy)) + r for _, (r, cx, cy), _ in paths.values()]
    reach += [float(np.abs(positions).max(initial=0.0)) for positions, _, _ in paths.values()]
    _arena_axes(ax, arena_half_width, max(max(reach) * 1.15, 1.0), title, legend_size=7)
    return save_figure(fig, path)


def _arena_axes(ax, half: float, extent: float, title: str, legend_size: int) -> None:
    """The arena's square, equal axes of ``+-extent`` metres (at most the arena's),
    grid, legend and title, as every planar picture has them."""
    ax.plot(
        [-half, half, half, -half, -half], [-half, -half, half, half, -half], color="0.6", lw=0.8
    )
    extent = min(extent, half * 1.05)
    ax.set_xlim(-extent, extent)
    ax.set_ylim(-extent, extent)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.grid(alpha=0.3)
    ax.legend(loc="upper right", fontsize=legend_size)
    if title:
        ax.set_title(textwrap.fill(title, 60), fontsize=9)


def save_figure(fig: plt.Figure, path: str | Path, tight: bool = True) -> Path:
    """Write ``fig`` to ``path`` (folders made as needed, ``tight_layout`` unless
    ``tight=False``) and close it."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    if tight:
        fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path


def plot_reward_profile(
    distance: np.ndarray, reward: np.ndarray, path: str | Path, *, radius: float, title: str
) -> Path:
    """Report Fig. 3: reward against the distance from the origin."""
    fig, ax = plt.subplots(figsize=(6, 3.4), dpi=110)
    ax.plot(distance, reward, color="tab:purple", lw=1.4)
    ax.axvline(radius, color="tab:green", ls="--", lw=1, label=f"target r = {radius:g} m")
    ax.set_xlabel("distance from the origin r (m)")
    ax.set_ylabel("reward")
    ax.set_title(textwrap.fill(title, 70), fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return save_figure(fig, path)


def plot_epsilon_per_episode(episode: np.ndarray, epsilon: np.ndarray, path: str | Path) -> Path:
    """Report Fig. 4: the epsilon each finished episode was explored with."""
    fig, ax = plt.subplots(figsize=(6, 3.4), dpi=110)
    ax.plot(episode, epsilon, ".", ms=3, alpha=0.6, color="tab:blue")
    ax.set_xlabel("episode (of each robot)")
    ax.set_ylabel("epsilon")
    ax.set_ylim(-0.02, 1.02)
    ax.set_title("epsilon applied per episode", fontsize=9)
    ax.grid(alpha=0.3)
    return save_figure(fig, path)


def moving_average(values: np.ndarray, window: int) -> np.ndarray:
    """Trailing mean over up to ``window`` values (same length as ``values``)."""
    values = np.asarray(values, dtype=np.float64)
    cumulative = np.cumsum(np.insert(values, 0, 0.0))
    counts = np.minimum(np.arange(1, len(values) + 1), window)
    return (cumulative[1:] - cumulative[np.arange(1, len(values) + 1) - counts]) / counts


def plot_episode_returns(returns: np.ndarray, path: str | Path, window: int = 20) -> Path:
    """Report Fig. 5a / 7a: the return of every finished episode and a moving average."""
    fig, ax = plt.subplots(figsize=(6, 3.4), dpi=110)
    index = np.arange(1, len(returns) + 1)
    ax.plot(index, returns, color="tab:blue", alpha=0.35, lw=0.8, label="episode return")
    if len(returns):
        ax.plot(
            index,
            moving_average(returns, window),
            color="tab:blue",
            lw=1.6,
            label=f"moving average ({window})",
        )
    ax.set_xlabel("finished episode")
    ax.set_ylabel("return")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return save_figure(fig, path)


def plot_policy_map(
    omega: np.ndarray,
    extent: float,
    path: str | Path,
    *,
    radius: float,
    title: str,
    omega_range: tuple[float, float] = (-1.0, 1.0),
) -> Path:
    """Report Fig. 6 / 8: the greedy omega over a grid of positions, with a colour bar."""
    fig, ax = plt.subplots(figsize=(5.6, 4.8), dpi=110)
    image = ax.imshow(
        omega,
        origin="lower",
        extent=(-extent, extent, -extent, extent),
        cmap="coolwarm",
        vmin=omega_range[0],
        vmax=omega_range[1],
    )
    angle = np.linspace(0, 2 * np.pi, 361)
    ax.plot(radius * np.cos(angle), radius * np.sin(angle), "k--", lw=0.8)
    fig.colorbar(image, ax=ax, label="greedy omega (rad/s), > 0 turns left")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_aspect("equal")
    ax.set_title(textwrap.fill(title, 60), fontsize=9)
    return save_figure(fig, path)
