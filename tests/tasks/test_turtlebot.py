"""Physics facts of the dm_control task: the robot moves as a unicycle should."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from circle_agent.tasks.turtlebot import domain as turtlebot
from circle_agent.tasks.turtlebot.metrics import fit_circle
from circle_agent.tasks.turtlebot.model import make_physics


def drive(env, omega: float, steps: int) -> np.ndarray:
    """Positions after each of ``steps`` steps at constant ``omega``."""
    env.reset()
    positions = []
    for _ in range(steps):
        env.step([omega])
        positions.append(env.physics.robot_position())
    return np.array(positions)


@pytest.fixture(scope="module")
def env():
    return turtlebot.load(max_steps=None)


def test_zero_turn_rate_drives_straight_at_the_linear_speed(env):
    positions = drive(env, 0.0, 100)  # 10 s
    distance = np.linalg.norm(positions[-1])
    assert distance == pytest.approx(0.3 * 10.0, rel=0.02)
    assert abs(positions[-1, 1]) < 1e-3  # along +x, the initial heading
    assert abs(env.physics.robot_heading()) < 1e-3


def test_omega_for_the_target_circle_traces_radius_three(env):
    # v / omega = 0.3 / 0.1 = 3 m; one lap takes 2 pi / 0.1 = 62.8 s.
    positions = drive(env, 0.1, 640)
    centre, radius = fit_circle(positions)
    assert radius == pytest.approx(3.0, rel=0.03)
    # Turning left from the origin, facing +x: the centre is at (0, +3).
    np.testing.assert_allclose(centre, [0.0, 3.0], atol=0.1)


@pytest.mark.parametrize("omega", [1.0, -1.0])
def test_full_turn_rate_gives_radius_point_three(env, omega):
    positions = drive(env, omega, 200)
    centre, radius = fit_circle(positions[20:])
    assert radius == pytest.approx(0.3, rel=0.03)
    assert math.copysign(1.0, centre[1]) == math.copysign(1.0, omega)


def test_robot_never_tips_over_under_bang_bang_steering(env):
    rng = np.random.default_rng(0)
    env.reset()
    lowest_up, heights = 1.0, []
    for _ in range(2000):
        timestep = env.step([rng.choice([-1.0, 1.0])])
        lowest_up = min(lowest_up, env.physics.robot_up()[2])
        heights.append(env.physics.named.data.xpos["robot", 2])
        if timestep.last():
            env.reset()
    assert lowest_up > 0.99  # body z axis within 8 degrees of vertical
    assert max(heights) - min(heights) < 0.005  # wheels and caster stay on the floor


def test_yaw_rate_follows_the_command(env):
    env.reset()
    for _ in range(20):
        env.step([0.5])
    assert env.physics.robot_velocity()[2] == pytest.approx(0.5, rel=0.02)


def test_leaving_the_workspace_terminates_with_discount_zero():
    env = turtlebot.load(max_steps=None)
    env.reset()
    steps, timestep = 0, None
    while steps < 400 and not (timestep and timestep.last()):
        timestep = env.step([0.0])
        steps += 1
    assert timestep.last() and timestep.discount == 0.0
    assert env.physics.robot_position()[0] > 10.0
    assert steps == pytest.approx(10.0 / 0.3 / 0.1, abs=3)


def test_time_limit_truncates_with_discount_one():
    env = turtlebot.load(max_steps=50)
    env.reset()
    steps = 0
    while True:
        timestep = env.step([0.1])
        steps += 1
        if timestep.last():
            break
    assert steps == 50 and timestep.discount == 1.0


def test_default_episode_limit_is_five_thousand_steps():
    env = turtlebot.load()
    assert env._step_limit == pytest.approx(4999.5)  # the last step is step 5000


def test_specs_and_observations():
    env = turtlebot.load()
    spec = env.action_spec()
    assert spec.shape == (1,) and spec.minimum == -1.0 and spec.maximum == 1.0
    obs = env.reset().observation
    assert set(obs) == {"position", "heading", "velocity", "goal"}
    np.testing.assert_array_equal(obs["goal"], np.array([3.0, 0.0, 0.0], dtype=np.float32))
    np.testing.assert_allclose(obs["position"], [0.0, 0.0], atol=1e-9)
    np.testing.assert_allclose(obs["heading"], [1.0, 0.0], atol=1e-9)
    np.testing.assert_allclose(obs["velocity"], [0.3, 0.0, 0.0], atol=1e-9)


def test_random_heading_is_seeded():
    def first_heading(seed):
        env = turtlebot.load(random_heading=True, random=seed)
        return env.reset().observation["heading"]

    np.testing.assert_array_equal(first_heading(3), first_heading(3))
    assert not np.allclose(first_heading(3), first_heading(4))


def test_task_reward_is_the_default_circle_reward():
    env = turtlebot.load()
    env.reset()
    for _ in range(3):
        timestep = env.step([0.5])
    physics = env.physics
    expected = turtlebot.default_reward()(physics.robot_position(), physics.robot_velocity())
    assert timestep.reward == pytest.approx(float(expected))
    assert 0 < timestep.reward < 1  # near the origin, turning: a small tangential reward


def test_wheel_speeds_follow_the_differential_drive_model():
    left, right = turtlebot.wheel_speeds(0.3, 0.1)
    radius = turtlebot.WHEEL_RADIUS
    assert (left + right) * radius / 2 == pytest.approx(0.3)
    assert (right - left) * radius / turtlebot.WHEEL_SEPARATION == pytest.approx(0.1)


def test_target_circle_and_workspace_are_drawn_and_visual_only():
    model = turtlebot.load(radius=2.0).physics.model
    names = [model.id2name(i, "geom") for i in range(model.ngeom)]
    ring = [i for i, name in enumerate(names) if name.startswith("target_ring")]
    border = [i for i, name in enumerate(names) if name.startswith("arena_")]
    assert len(ring) > 20 and len(border) == 4
    for index in ring:
        assert np.hypot(*model.geom_pos[index, :2]) == pytest.approx(2.0)
    for index in ring + border:
        assert model.geom_contype[index] == 0 and model.geom_conaffinity[index] == 0


@pytest.mark.parametrize("num_robots", [1, 32])
def test_target_ring_segments_lie_along_the_circle_and_close_it(num_robots):
    model = make_physics(radius=2.5, num_robots=num_robots).model
    names = [model.id2name(i, "geom") for i in range(model.ngeom)]
    ring = [i for i, name in enumerate(names) if name.startswith("target_ring")]
    robots = {name.rsplit("_", 1)[-1] for name in names if name and name.startswith("chassis")}
    assert len(robots) == num_robots
    # Each capsule's axis (its local z) is the circle's tangent at its centre.
    for index in ring:
        x, y = model.geom_pos[index, :2]
        tangent = np.array([-y, x]) / np.hypot(x, y)
        z_axis = np.empty(3)
        mujoco.mju_rotVecQuat(z_axis, np.array([0.0, 0.0, 1.0]), model.geom_quat[index])
        assert abs(float(np.dot(z_axis[:2], tangent))) == pytest.approx(1.0, abs=1e-9)
    # The half-lengths add up to the circumference.
    assert len(ring) == 96
    assert 2 * model.geom_size[ring, 1].sum() == pytest.approx(2 * math.pi * 2.5)
