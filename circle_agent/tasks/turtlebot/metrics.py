"""Circle metrics of a trajectory: radius error, fitted circle, laps, ``circling``.

Pure NumPy on an array of planar positions ``[T, 2]``; no TorchRL here. All
are measured about the commanded circle (radius, centre); with the centre
(0, 0), today's circle about the origin, the subtraction is exact.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np


def fit_circle(positions: np.ndarray) -> tuple[np.ndarray, float]:
    """Least-squares circle through ``positions`` ``[T, 2]`` -> (centre, radius).

    The algebraic (Kasa) fit: solve ``x^2 + y^2 = 2 a x + 2 b y + c`` for
    (a, b, c) by linear least squares; centre (a, b), radius
    ``sqrt(c + a^2 + b^2)``. Exact for points on a circle.
    """
    x, y = positions[:, 0], positions[:, 1]
    design = np.stack([2 * x, 2 * y, np.ones_like(x)], axis=1)
    (a, b, c), *_ = np.linalg.lstsq(design, x**2 + y**2, rcond=None)
    return np.array([a, b]), float(np.sqrt(max(c + a**2 + b**2, 0.0)))


def laps_around_origin(positions: np.ndarray) -> float:
    """Net polar angle swept about the origin, in turns (sign dropped); pass positions
    relative to a centre for the laps about it."""
    angle = np.unwrap(np.arctan2(positions[:, 1], positions[:, 0]))
    return float(abs(angle[-1] - angle[0]) / (2 * np.pi))


@dataclass(frozen=True)
class CircleMetrics:
    """What one greedy rollout says about circling; ``circling`` is the verdict."""

    SUCCESS = "circling"

    radius_error: float
    """Mean ``| |p - c| - R |`` over the window (m)."""
    center_offset: float
    """Distance of the fitted circle's centre from the commanded centre (m)."""
    fitted_radius: float
    laps: float
    steps: int
    """Steps the rollout lasted (fewer than asked if the robot left the arena)."""
    circling: bool

    @property
    def success(self) -> bool:
        return self.circling

    @property
    def score(self) -> float:
        """Higher is better among rollouts that do not circle."""
        return -self.radius_error

    def label(self) -> str:
        verdict = "circling" if self.circling else "no"
        return f"{verdict} err={self.radius_error:.2f} laps={self.laps:.1f}"

    def as_dict(self) -> dict[str, float | int | bool]:
        return asdict(self)


def circle_metrics(
    positions: np.ndarray,
    radius: float,
    window_start: int,
    max_radius_error: float,
    min_laps: float,
    center: tuple[float, float] | np.ndarray = (0.0, 0.0),
) -> CircleMetrics:
    """Metrics on ``positions[window_start:]`` of one rollout about the circle of
    ``radius`` round ``center``: a pair, or one ``[T, 2]`` row per position (a goal
    that changes during the rollout, with ``radius`` then ``[T]`` too).

    A rollout that ended before ``window_start`` (the robot left the arena)
    is measured on its whole length and never counts as ``circling``.
    """
    positions = np.asarray(positions, dtype=np.float64)
    steps = len(positions)
    complete = steps > window_start + 2
    start = window_start if complete else 0
    centre = np.broadcast_to(np.asarray(center, dtype=np.float64), positions.shape)[start:]
    radius = np.broadcast_to(np.asarray(radius, dtype=np.float64), (steps,))[start:]
    window = positions[start:] - centre
    radius_error = float(np.abs(np.linalg.norm(window, axis=1) - radius).mean())
    fitted_centre, fitted_radius = fit_circle(window)
    laps = laps_around_origin(window)
    circling = complete and radius_error <= max_radius_error and laps >= min_laps
    return CircleMetrics(
        radius_error=radius_error,
        center_offset=float(np.linalg.norm(fitted_centre)),
        fitted_radius=fitted_radius,
        laps=laps,
        steps=steps,
        circling=bool(circling),
    )
