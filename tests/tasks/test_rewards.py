"""Reward values of the report's variants at chosen distances."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from circle_agent.tasks.turtlebot.rewards import (
    InverseErrorReward,
    LorentzTangentialReward,
    SmoothTangentialReward,
    SoftTangentialReward,
    SparseBandReward,
    TangentialReward,
    radius_error,
    state_reward,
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


@pytest.mark.parametrize(
    "reward",
    [
        TangentialReward(radius=3.0, cap=10.0),
        InverseErrorReward(radius=3.0, cap=2.0, floor=0.3),
        SparseBandReward(radius=3.0, band=0.25),
        SoftTangentialReward(radius=3.0, cap=10.0),
        SmoothTangentialReward(radius=3.0, cap=10.0, turn_cost=0.5),
        LorentzTangentialReward(radius=3.0, cap=10.0, width=0.1),
    ],
    ids=["tangential", "inverse_cap2_floor", "sparse_band", "tangential_soft",
         "tangential_smooth", "tangential_lorentz"],
)
@pytest.mark.parametrize("with_goal", [False, True])
def test_state_reward_in_numpy_is_the_torch_reward_bit_for_bit(reward, with_goal):
    # The step paths pay state_reward (NumPy float32), HER's relabelling the same
    # reward on torch tensors: a learner must see one number for one state. States near
    # the ring, where the reward is steep, and one robot as well as 32.
    rng = np.random.default_rng(1)
    radius = rng.uniform(2.5, 3.5, size=(4000, 1))
    angle = rng.uniform(0, 2 * np.pi, size=(4000, 1))
    position = np.concatenate([radius * np.cos(angle), radius * np.sin(angle)], axis=-1)
    velocity = rng.uniform(-0.3, 0.3, size=(4000, 3))
    goal = None
    if with_goal:
        goal = np.column_stack([rng.uniform(1, 5, 4000), rng.uniform(-2, 2, (4000, 2))])
        goal = goal.astype(np.float32)
    in_torch = reward(
        *(torch.from_numpy(a.astype(np.float32)) for a in (position, velocity)),
        None if goal is None else torch.from_numpy(goal),
    ).numpy()
    in_numpy = state_reward(reward, position, velocity, goal)
    assert in_numpy.dtype == np.float32 and in_numpy.shape == (4000,)
    np.testing.assert_array_equal(in_numpy.view(np.int32), in_torch.view(np.int32))
    one = state_reward(reward, position[:1], velocity[:1], None if goal is None else goal[:1])
    assert one.view(np.int32)[0] == in_torch.view(np.int32)[0]


def test_of_distance_and_radius_error():
    reward = InverseErrorReward(radius=3.0, cap=10.0)
    distances = torch.tensor([0.0, 2.0, 3.0, 4.0])
    torch.testing.assert_close(reward.of_distance(distances), torch.tensor([1 / 3, 1.0, 10.0, 1.0]))
    assert float(radius_error(np.array([0.0, -4.0]), 3.0)) == pytest.approx(1.0)
    assert float(radius_error(np.array([0, -4]), 3.0)) == pytest.approx(1.0)  # integers too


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


@pytest.mark.parametrize(
    ("r", "expected"),
    # 1 / (e + 0.1) driving tangentially: 10 on the ring, then falling at every distance.
    [(3.0, 10.0), (3.01, 1 / 0.11), (2.95, 1 / 0.15), (3.1, 5.0), (2.0, 1 / 1.1), (0.5, 1 / 2.6)],
)
def test_soft_tangential_keeps_paying_for_precision(r, expected):
    reward = SoftTangentialReward(radius=3.0, cap=10.0)
    along = np.array([0.0, 0.3, 0.0])  # tangential at (r, 0)
    assert float(reward(np.array([r, 0.0]), along)) == pytest.approx(expected)


def test_soft_tangential_orders_states_the_capped_one_ties():
    capped, soft = TangentialReward(radius=3.0, cap=10.0), SoftTangentialReward(radius=3.0)
    along = np.array([[0.0, 0.3, 0.0]] * 3)
    near = np.array([[3.0, 0.0], [3.02, 0.0], [3.08, 0.0]])
    np.testing.assert_allclose(capped(near, along), 10.0)
    paid = soft(near, along)
    assert paid[0] > paid[1] > paid[2]
    assert float(soft(np.array([3.0, 0.0]), np.array([0.3, 0.0, 0.0]))) == pytest.approx(0.0)
    with pytest.raises(ValueError, match="SoftTangentialReward needs the velocity"):
        soft(np.array([3.0, 0.0]))


@pytest.mark.parametrize(
    ("r", "omega", "expected"),
    [
        (3.0, 0.1, 10.0 * (1 - 0.5 * 0.01)),  # the circle's own turn: 0.5% off the cap
        (3.0, 0.0, 10.0),
        (3.0, 0.7, 10.0 * (1 - 0.5 * 0.49)),  # weaving: a quarter of the reward gone
        (3.0, -1.0, 5.0),
        (3.1, 0.1, 5.0 * (1 - 0.5 * 0.01)),  # 1 / (0.1 + 0.1)
        (2.0, 0.4, (1 / 1.1) * (1 - 0.5 * 0.16)),
    ],
)
def test_tangential_smooth_pays_less_for_every_turn(r, omega, expected):
    reward = SmoothTangentialReward(radius=3.0, cap=10.0, turn_cost=0.5)
    velocity = np.array([0.0, 0.3, omega])  # tangential at (r, 0)
    assert float(reward(np.array([r, 0.0]), velocity)) == pytest.approx(expected, rel=1e-6)
    strong = SmoothTangentialReward(radius=3.0, cap=10.0, turn_cost=2.0)
    assert float(strong(np.array([3.0, 0.0]), np.array([0.0, 0.3, 0.8]))) == 0.0  # clipped at 0


@pytest.mark.parametrize(
    ("r", "expected"),
    [(3.0, 10.0), (3.1, 5.0), (2.9, 5.0), (3.01, 10.0 / 1.01), (4.0, 10.0 / 101.0)],
)
def test_tangential_lorentz_pays_half_the_cap_width_metres_off(r, expected):
    reward = LorentzTangentialReward(radius=3.0, cap=10.0, width=0.1)
    tangential = np.array([0.0, 0.3, 0.1])  # at (r, 0), driving around the centre
    assert float(reward(np.array([r, 0.0]), tangential)) == pytest.approx(expected, rel=1e-6)
    radial = np.array([0.3, 0.0, 0.0])
    assert float(reward(np.array([r, 0.0]), radial)) == 0.0  # straight at the centre
