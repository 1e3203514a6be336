"""The talk's pictures of Perlin noise: 1-D noise beside random values, a 2-D
field, and "noise as velocity" (ants whose heading follows the noise)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import torch
from matplotlib.animation import FuncAnimation, PillowWriter

from circle_agent.common.perlin import PerlinNoise
from circle_agent.common.plots import plt, save_figure


def plot_noise_vs_random(seed: int, path: Path, octaves: int = 1, length: float = 10.0) -> Path:
    """1-D Perlin noise over ``length`` lattice units beside uniform random values."""
    noise = PerlinNoise(1, seed)
    x = torch.linspace(0, length, 500)
    values = noise.fractal(x[:, None], octaves=octaves).numpy()
    rng = np.random.default_rng(seed)
    random_x = np.arange(int(length * 5)) / 5
    fig, (left, right) = plt.subplots(1, 2, figsize=(10, 3.2), dpi=110, sharey=True)
    left.plot(random_x, rng.uniform(-1, 1, size=random_x.size), "o-", ms=3, lw=0.8)
    left.set_title("uniform random values")
    right.plot(x.numpy(), values, lw=1.2, color="tab:orange")
    right.plot(np.arange(int(length) + 1), np.zeros(int(length) + 1), "k.", ms=5)
    right.set_title(f"Perlin noise ({octaves} octave{'s' if octaves > 1 else ''}), lattice dots")
    for ax in (left, right):
        ax.set_xlabel("x")
        ax.grid(alpha=0.3)
    left.set_ylim(-1.05, 1.05)
    return save_figure(fig, path)


def plot_noise_field(seed: int, path: Path, octaves: int = 1, size: float = 8.0) -> Path:
    """A 2-D noise field over ``size`` x ``size`` lattice units."""
    noise = PerlinNoise(2, seed)
    axis = torch.linspace(0, size, 256)
    grid = torch.stack(torch.meshgrid(axis, axis, indexing="xy"), dim=-1)
    field = noise.fractal(grid, octaves=octaves).numpy()
    fig, ax = plt.subplots(figsize=(5.2, 4.6), dpi=110)
    image = ax.imshow(field, origin="lower", extent=(0, size, 0, size), cmap="viridis")
    fig.colorbar(image, ax=ax, label="noise")
    ax.set_title(f"2-D Perlin noise, {octaves} octave{'s' if octaves > 1 else ''}")
    return save_figure(fig, path)


def ant_paths(
    seed: int,
    ants: int = 200,
    steps: int = 300,
    frequency: float = 0.25,
    step_size: float = 0.05,
    time_scale: float = 0.0,
) -> np.ndarray:
    """Noise as velocity: each ant turns to the heading ``2 pi * noise(x, y, t)``.

    Returns positions ``[steps + 1, ants, 2]`` in a 10 x 10 box. With
    ``time_scale > 0`` the field drifts (the noise's third dimension is time).
    """
    noise = PerlinNoise(3, seed)
    generator = torch.Generator().manual_seed(seed)
    position = torch.rand(ants, 2, generator=generator, dtype=torch.float64) * 10
    paths = [position.clone()]
    for step in range(steps):
        time = torch.full((ants, 1), step * time_scale, dtype=torch.float64)
        heading = 2 * math.pi * noise(torch.cat([position * frequency, time], dim=-1))
        position = position + step_size * torch.stack([heading.cos(), heading.sin()], dim=-1)
        paths.append(position.clone())
    return torch.stack(paths).numpy()


def plot_ants(paths: np.ndarray, path: Path) -> Path:
    fig, ax = _ants_axes(paths)
    for ant in range(paths.shape[1]):
        ax.plot(paths[:, ant, 0], paths[:, ant, 1], lw=0.6, alpha=0.7)
    ax.set_title(f"{paths.shape[1]} ants steered by noise, {paths.shape[0] - 1} steps")
    return save_figure(fig, path)


def animate_ants(paths: np.ndarray, path: Path, frames: int = 40, fps: int = 12) -> Path:
    """The same paths growing over time, as an animated GIF."""
    fig, ax = _ants_axes(paths)
    lines = [ax.plot([], [], lw=0.6, alpha=0.7)[0] for _ in range(paths.shape[1])]
    heads = ax.plot([], [], "k.", ms=2)[0]
    ends = np.linspace(1, paths.shape[0], frames).astype(int)

    def draw(frame: int):
        end = ends[frame]
        for ant, line in enumerate(lines):
            line.set_data(paths[:end, ant, 0], paths[:end, ant, 1])
        heads.set_data(paths[end - 1, :, 0], paths[end - 1, :, 1])
        return [*lines, heads]

    animation = FuncAnimation(fig, draw, frames=frames, blit=True)
    path.parent.mkdir(parents=True, exist_ok=True)
    animation.save(path, writer=PillowWriter(fps=fps))
    plt.close(fig)
    return path


def _ants_axes(paths: np.ndarray):
    fig, ax = plt.subplots(figsize=(5.2, 5.2), dpi=100)
    low, high = paths.min(axis=(0, 1)), paths.max(axis=(0, 1))
    ax.set_xlim(low[0], high[0])
    ax.set_ylim(low[1], high[1])
    ax.set_aspect("equal")
    ax.set_xticks([])
    ax.set_yticks([])
    return fig, ax
