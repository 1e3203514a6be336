"""Reward values of the report's variants at chosen distances."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from circle_agent.tasks.turtlebot.rewards import (
    InverseErrorReward,
    SparseBandReward,
    TangentialReward,
    radius_error,
)


def at_distance(reward, r):
    return float(reward(np.array([r, 0.0])))


@pytest.mark.parametrize(
    ("r", "expected"),
    [(3.0, 10.0), (3.05, 10.0), (3.1, 10.0), (3.2, 5.0), (2.0, 1.0), (3.5, 2.0), (0.0, 1 / 3)],
)
def test_inverse_cap10(r, expected):
    reward = InverseErrorReward(radius=3.0, cap=10.0)
    assert at_distance(reward, r) == pytest.approx(expected)


@pytest.mark.parametrize(
    ("r", "expected"),
    # 1/e capped at 2; values below 0.3 (e > 3.33 m) are set to 0.
    [(3.0, 2.0), (2.5, 2.0), (2.0, 1.0), (0.0, 1 / 3), (6.2, 1 / 3.2), (7.0, 0.0), (9.9, 0.0)],
)
def test_inverse_cap2_floor(r, expected):
    reward = InverseErrorReward(radius=3.0, cap=2.0, floor=0.3)
    assert at_distance(reward, r) == pytest.approx(expected)


def test_reward_depends_on_distance_only():
    reward = InverseErrorReward(radius=3.0, cap=10.0)
    angles = np.linspace(0, 2 * np.pi, 7)
    points = np.stack([2.4 * np.cos(angles), 2.4 * np.sin(angles)], axis=-1)
    np.testing.assert_allclose(reward(points), 1 / 0.6)


def test_numpy_and_torch_batches_agree():
    reward = InverseErrorReward(radius=3.0, cap=2.0, floor=0.3)
    rng = np.random.default_rng(0)
    points = rng.uniform(-10, 10, size=(4, 5, 2))
    from_numpy = reward(points)
    from_torch = reward(torch.as_tensor(points))
    assert from_numpy.shape == (4, 5) and from_torch.shape == (4, 5)
    np.testing.assert_allclose(from_torch.numpy(), from_numpy)


def test_of_distance_and_radius_error():
    reward = InverseErrorReward(radius=3.0, cap=10.0)
    distances = torch.tensor([0.0, 2.0, 3.0, 4.0])
    torch.testing.assert_close(reward.of_distance(distances), torch.tensor([1 / 3, 1.0, 10.0, 1.0]))
    assert float(radius_error(np.array([0.0, -4.0]), 3.0)) == pytest.approx(1.0)


def test_tangential_pays_for_driving_along_the_circle_only():
    reward = TangentialReward(radius=3.0, cap=10.0)
    on_ring = np.array([3.0, 0.0])
    assert float(reward(on_ring, np.array([0.0, 0.3, 0.0]))) == pytest.approx(10.0)
    assert float(reward(on_ring, np.array([0.0, -0.3, 0.0]))) == pytest.approx(10.0)  # clockwise
    assert float(reward(on_ring, np.array([0.3, 0.0, 0.0]))) == pytest.approx(0.0)  # outwards
    diagonal = np.array([0.3, 0.3, 0.0]) / np.sqrt(2)
    assert float(reward(on_ring, diagonal)) == pytest.approx(10.0 * np.sqrt(0.5))
    inside = np.array([0.0, 2.0])
    assert float(reward(inside, np.array([-0.3, 0.0]))) == pytest.approx(1.0)
    with pytest.raises(ValueError, match="velocity"):
        reward(on_ring)


@pytest.mark.parametrize(
    ("r", "expected"), [(3.0, 1.0), (3.25, 1.0), (2.8, 1.0), (3.3, 0.0), (0.0, 0.0)]
)
def test_sparse_band(r, expected):
    assert at_distance(SparseBandReward(radius=3.0, band=0.25), r) == expected
