"""The bench's physics-floor and bare-env rows count robot steps for every robot count."""

import pytest

from circle_agent.bench.env_rows import bare_env_rate, raw_mujoco_batched
from tests.conftest import compose_config


@pytest.mark.parametrize("robots", [1, 3])
def test_batched_floor_counts_robot_steps(robots):
    run = raw_mujoco_batched(compose_config([f"env.num_robots={robots}"]), steps=5)
    assert run() == 5 * robots


@pytest.mark.parametrize("robots", [1, 3])
def test_the_bare_env_row_counts_the_frames_of_every_robot(robots):
    run = bare_env_rate(compose_config([f"env.num_robots={robots}"]), steps=4)
    assert run() == 4 * robots
