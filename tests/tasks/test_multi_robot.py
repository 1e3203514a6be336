"""The batched environment: N robots in one model move exactly as the single-robot task."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch
from torchrl.envs.utils import check_env_specs

from circle_agent.tasks.turtlebot import domain as turtlebot
from circle_agent.tasks.turtlebot.env import MultiRobotEnv
from tests.conftest import compose_config, env_for


def single_robot_path(omegas: np.ndarray) -> np.ndarray:
    env = turtlebot.load(max_steps=None)
    env.reset()
    path = []
    for omega in omegas:
        env.step([omega])
        path.append(env.physics.robot_position().copy())
    return np.array(path)


def test_each_robot_moves_exactly_as_the_single_robot_task():
    rng = np.random.default_rng(0)
    omegas = rng.choice(np.linspace(-1, 1, 21), size=(300, 4))
    env = MultiRobotEnv(4)
    td = env.reset()
    paths = []
    for step_omegas in omegas:
        td["action"] = torch.from_numpy(step_omegas).unsqueeze(-1)
        td = env.step(td)["next"]
        paths.append(td["position"].numpy().copy())
    paths = np.array(paths)
    for robot in range(4):
        np.testing.assert_array_equal(paths[:, robot], single_robot_path(omegas[:, robot]))


def test_robots_reset_independently():
    env = MultiRobotEnv(3)
    td = env.reset()
    for _ in range(50):
        td["action"] = torch.tensor([[0.0], [0.1], [1.0]], dtype=torch.float64)
        td = env.step(td)["next"]
    before = td["position"].clone()
    td["_reset"] = torch.tensor([[False], [True], [False]])
    after = env.reset(td)["position"]
    torch.testing.assert_close(after[1], torch.zeros(2, dtype=torch.float64), atol=1e-9, rtol=0)
    torch.testing.assert_close(after[[0, 2]], before[[0, 2]])


def test_a_robot_that_leaves_is_terminated_alone():
    env = MultiRobotEnv(2)
    td = env.reset()
    for _ in range(340):
        td["action"] = torch.tensor([[0.0], [0.1]], dtype=torch.float64)
        out = env.step(td)["next"]
        if out["done"].any():
            break
        td = out
    assert out["terminated"].squeeze(-1).tolist() == [True, False]
    assert out["position"][0, 0] > 10.0


@pytest.mark.parametrize("robots", [2, 8])
def test_make_env_with_several_robots(robots):
    env = env_for(compose_config([f"env.num_robots={robots}", "env.max_steps=30"]), seed=0)
    check_env_specs(env)
    td = env.rollout(70, break_when_any_done=False)
    assert td.shape == (robots, 70)
    # StepCounter truncates every robot after 30 steps, then counting restarts.
    step_count = td["next", "step_count"]
    assert step_count[0, 29].item() == 30 and step_count[0, 30].item() == 1
    assert td["next", "truncated"][:, 29].all()


def stepped_keys(env, actions: torch.Tensor, keys: list[str]) -> dict[str, torch.Tensor]:
    """``keys`` of every step's ``next`` when ``env`` takes ``actions``, stacked on time."""
    td, steps = env.reset(), []
    for action in actions:
        td["action"] = action
        out, td = env.step_and_maybe_reset(td)
        steps.append(out["next"].select(*keys).clone())
    return torch.stack(steps).to_dict()


@pytest.mark.parametrize("reward", ["tangential", "inverse_cap2_floor"])
def test_batched_make_env_gives_each_robot_the_single_robot_numbers(reward):
    # MultiRobotEnv makes its float32 state and reward itself; the one-robot
    # env gets them from DoubleToFloat and CircleRewardTransform.
    start = ["env.random_heading=false", "env.start_radius=0", f"reward={reward}"]
    keys = ["observation", "position", "heading", "velocity", "reward", "done"]
    actions = torch.from_numpy(np.random.default_rng(1).integers(0, 21, size=(200, 3)))
    batched = env_for(compose_config([*start, "env.num_robots=3"]))
    assert batched.base_env.float_dtype == torch.float32
    # On the env's device, so that torchrl's collector need not move it each step.
    assert batched.base_env.reset().device == batched.device == torch.device("cpu")
    batched_steps = stepped_keys(batched, actions, keys)
    assert batched_steps["reward"].dtype == torch.float32
    assert batched_steps["reward"].abs().sum() > 0
    for robot in range(3):
        single = env_for(compose_config([*start, "env.num_robots=1"]))
        single_steps = stepped_keys(single, actions[:, robot], keys)
        for key in keys:
            torch.testing.assert_close(
                batched_steps[key][:, robot], single_steps[key], rtol=0, atol=0
            )


def test_the_batched_env_is_built_without_the_dm_control_suite():
    """In a fresh interpreter: the default training env (32 robots) builds and steps
    without ``dm_control.suite``, whose package init imports every suite domain."""
    code = """
import sys
from tests.conftest import compose_config
from circle_agent.tasks.registry import make_task
env = make_task(compose_config([])).make_env()
env.rollout(3)
print(sorted(m for m in ("dm_control.suite", "scipy") if m in sys.modules))
"""
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=120,
        cwd=Path(__file__).parents[2],
    )
    assert out.stdout.strip().splitlines()[-1] == "[]"
