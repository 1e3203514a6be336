"""The export's files, the controller that drives them without torch, and its ROS 2 node
(the closed loop of a trained policy is in ``tests/run/test_learning.py``)."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest
import torch

from circle_agent.deploy import CircleController, CommandLoop, yaw_of_quaternion
from circle_agent.run.checkpoint import BEST, CHECKPOINT_DIR
from circle_agent.run.export_cli import main as export_main
from circle_agent.tasks.turtlebot.observation import OBSERVATION_MODES
from tests.conftest import agent_for, checkpoint_for, compose_config, exploration_for, task_for


def saved_run(tmp_path, overrides: list[str]):
    """A run dir holding an untrained policy of the config (its shapes are what count)."""
    cfg = compose_config(overrides)
    agent = agent_for(cfg)
    checkpoint_for(agent, exploration_for(cfg), {}, cfg).save(tmp_path / CHECKPOINT_DIR / BEST)
    return cfg, agent.q_network, tmp_path


def greedy(q_network, observation: np.ndarray) -> int:
    from circle_agent.dqn.network import q_value_net

    with torch.no_grad():
        return int(q_value_net(q_network)(torch.from_numpy(observation)).argmax())


@pytest.mark.parametrize(
    "overrides",
    [*([f"env.obs={mode}", "env.history=3"] for mode in OBSERVATION_MODES),
     ["goal=random", "goal.in_observation=true"]],
    ids=[*OBSERVATION_MODES, "goal_conditioned"],
)
def test_the_controller_sees_what_the_env_shows_and_acts_as_the_torch_policy(tmp_path, overrides):
    from circle_agent.tasks.turtlebot.observation import FrameHistory

    cfg, q_network, run = saved_run(tmp_path / "run", overrides)
    assert export_main([f"checkpoint={run}", f"out={tmp_path / 'export'}"]) == 0
    controller = CircleController.from_export(tmp_path / "export")
    task = task_for(cfg)
    observation, goal = task.observation, task.goals.goal
    history = FrameHistory(observation.history)
    rng = np.random.default_rng(0)
    # Poses of a drive (a step of v * dt = 0.03 m, the heading wandering), as odometry
    # gives them: uniform random poses would make steps of metres, which no robot
    # drives, and the displacement observation hundreds of units.
    position, yaw = rng.uniform(-6, 6, size=2), rng.uniform(-math.pi, math.pi)
    for step in range(200):
        yaw += rng.uniform(-0.1, 0.1)
        position = position + 0.03 * np.array([math.cos(yaw), math.sin(yaw)])
        heading = np.array([math.cos(yaw), math.sin(yaw)])
        state = {"position": position, "heading": heading, "goal": goal}
        frame = torch.from_numpy(observation(state))
        expected = (history.reset(frame) if step == 0 else history.push(frame)).numpy()
        seen = observation.finish(expected)  # the stack itself but for xy_displacement
        np.testing.assert_array_equal(
            controller.observe(float(position[0]), float(position[1]), yaw), seen
        )
        controller._frames.pop()  # observe moved the history on: take the step back
        action = controller.action(float(position[0]), float(position[1]), yaw)
        np.testing.assert_array_equal(np.concatenate(tuple(controller._frames)), expected)
        assert action == greedy(q_network, seen)
    assert controller.contract["observation"]["size"] == task.observation_size


def test_torchscript_gives_the_same_actions(tmp_path):
    _, q_network, run = saved_run(tmp_path / "run", [])
    assert export_main([f"checkpoint={run}", "format=torchscript", f"out={tmp_path}"]) == 0
    contract = json.loads((tmp_path / "policy.json").read_text())
    assert contract["format"] == "torchscript" and contract["model"] == "policy.pt"
    policy = torch.jit.load(str(tmp_path / "policy.pt"))
    observations = torch.randn(64, 4)
    expected = [greedy(q_network, row.numpy()) for row in observations]
    assert policy(observations).tolist() == expected
    with pytest.raises(ValueError, match="format 'torchscript', expected onnx"):
        CircleController.from_export(tmp_path)


@pytest.mark.parametrize(
    ("with_checkpoint", "args", "message"),
    [
        (True, ["format=tflite"], "format: expected onnx or torchscript (got 'tflite')"),
        (False, ["policy=oracle"], "policy: export takes checkpoint=PATH"),
        (False, [], "checkpoint: missing"),
        (True, ["env.n_actions=0"], "env.n_actions"),
    ],
)
def test_bad_export_commands_are_one_line_and_write_nothing(
    tmp_path, capsys, with_checkpoint, args, message
):
    _, _, run = saved_run(tmp_path / "run", [])
    given = [f"checkpoint={run}"] if with_checkpoint else []
    assert export_main([*given, *args, f"out={tmp_path / 'out'}"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: ") and message in err and "\n" not in err
    assert not (tmp_path / "out").exists()


def test_yaw_of_quaternion():
    for yaw in (-3.0, -1.0, 0.0, 0.5, 2.0, 3.1):
        assert yaw_of_quaternion(0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2)) == pytest.approx(
            yaw
        )


class Counting:
    """A stand-in controller: counts steps and resets."""

    def __init__(self):
        self.steps, self.resets = 0, 0

    def step(self, x, y, yaw):
        self.steps += 1
        return 0.3, 0.1

    def reset(self):
        self.resets += 1


def test_the_command_loop_stops_on_a_stale_pose_and_restarts_the_history():
    controller = Counting()
    loop = CommandLoop(controller, stale_after_s=0.5)
    assert loop.command(0.0) == (0.0, 0.0)  # no pose yet
    loop.pose(1.0, 2.0, 0.0, stamp_s=10.0)
    assert loop.command(10.1) == (0.3, 0.1)
    assert loop.command(10.6) == (0.0, 0.0)  # 0.6 s old
    assert controller.resets == 1
    loop.pose(1.0, 2.0, 0.0, stamp_s=11.0)
    assert loop.command(11.05) == (0.3, 0.1) and controller.steps == 2
    with pytest.raises(ValueError, match="stale_after_s"):
        CommandLoop(controller, stale_after_s=0)


def test_the_ros2_node_imports_without_ros_and_says_what_it_needs():
    code = (
        "import sys; import circle_agent.deploy.ros2_node as node; "
        "assert 'rclpy' not in sys.modules and 'torch' not in sys.modules; "
        "sys.exit(node.main([]))"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert done.returncode == 2, done.stderr
    assert done.stderr.strip() == (
        "error: ros2_node needs a ROS 2 install (rclpy, nav_msgs, geometry_msgs)"
    )
