"""The bench's physics-floor rows count robot steps for every robot count."""

import pytest

from circle_agent.bench.env_rows import raw_mujoco_batched
from tests.conftest import compose_config


@pytest.mark.parametrize("robots", [1, 3])
def test_batched_floor_counts_robot_steps(robots):
    run = raw_mujoco_batched(compose_config([f"env.num_robots={robots}"]), steps=5)
    assert run() == 5 * robots
