"""Circle metrics on synthetic trajectories."""

from __future__ import annotations

import numpy as np
import pytest

from circle_agent.tasks.turtlebot.metrics import circle_metrics, fit_circle, laps_around_origin


def circle(centre, radius, turns, n=2000):
    angle = np.linspace(0, 2 * np.pi * turns, n)
    return np.stack([centre[0] + radius * np.cos(angle), centre[1] + radius * np.sin(angle)], 1)


def test_fit_recovers_centre_and_radius():
    centre, radius = fit_circle(circle((1.5, -0.5), 2.2, 0.7))
    np.testing.assert_allclose(centre, [1.5, -0.5], atol=1e-9)
    assert radius == pytest.approx(2.2)


def test_laps_count_turns_about_the_origin_only():
    assert laps_around_origin(circle((0, 0), 3, 2.5)) == pytest.approx(2.5, abs=1e-3)
    # A circle that does not enclose the origin sweeps no net angle about it.
    assert laps_around_origin(circle((5, 0), 1, 3)) == pytest.approx(0.0, abs=1e-6)


def test_centred_circle_is_circling():
    path = circle((0, 0), 3.1, 3)
    m = circle_metrics(path, radius=3.0, window_start=500, max_radius_error=0.25, min_laps=1)
    assert m.circling and m.radius_error == pytest.approx(0.1)
    assert m.center_offset == pytest.approx(0.0, abs=1e-6) and m.fitted_radius == pytest.approx(3.1)


def test_offset_circle_through_the_origin_is_not():
    # The report's failure mode: constant omega from the origin, circle centred at (0, 3).
    path = circle((0, 3), 3.0, 3) - [3.0, 0.0] + [3.0, 0.0]
    m = circle_metrics(path, radius=3.0, window_start=500, max_radius_error=0.25, min_laps=1)
    assert not m.circling and m.center_offset == pytest.approx(3.0)


def test_rollout_shorter_than_the_window_never_circles():
    path = circle((0, 0), 3.0, 0.2, n=100)
    m = circle_metrics(path, radius=3.0, window_start=500, max_radius_error=0.25, min_laps=0)
    assert not m.circling and m.steps == 100
