"""The oracle: a feedback controller on the 21-omega grid, evaluated as a policy is."""

from __future__ import annotations

import json
import math

import pytest
import torch

from circle_agent.dqn.network import q_value_actor, q_value_net
from tests.conftest import compose_config, run_module, task_for

ORACLE_RADIUS_ERROR = 0.005
"""Bound on the oracle's mean radius error (m): 0.0014 m measured from the origin start."""


def _oracle_evaluation(overrides: list[str]):
    task = task_for(compose_config(overrides))
    policy = q_value_actor(task.oracle(), task.n_actions)
    evaluator = task.make_evaluator()
    try:
        return evaluator(policy, q_value_net(policy))
    finally:
        evaluator.close()


@pytest.mark.parametrize("rollout", ["mujoco", "torchrl"])
def test_oracle_circles_through_the_evaluation_code(rollout):
    result = _oracle_evaluation([f"eval.rollout={rollout}"])
    assert result.success
    assert result.metrics.radius_error < ORACLE_RADIUS_ERROR
    assert result.metrics.center_offset < ORACLE_RADIUS_ERROR
    assert result.metrics.laps > 2  # 2000 - 500 steps of 0.1 s at 0.3 m/s: 2.39 laps


def test_oracle_drives_another_configured_circle():
    result = _oracle_evaluation(["env.radius=2.0", "eval.steps=1500"])
    assert result.success
    assert abs(result.metrics.fitted_radius - 2.0) < 0.01


def test_oracle_command_on_the_circle_is_the_feed_forward_turn_rate():
    task = task_for(compose_config())
    oracle = task.oracle()
    scale = task.env_cfg.position_scale
    # On the ring at (3, 0), heading +y (counter-clockwise tangent): omega = v / R.
    on_ring = torch.tensor([3.0 / scale, 0.0, 0.0, 1.0])
    assert float(oracle.command(on_ring)) == pytest.approx(0.3 / 3.0)
    assert int(oracle(on_ring).argmax()) == 11  # grid value 0.1
    # Outside the ring, heading along the tangent: turns left, toward the circle.
    outside = torch.tensor([4.0 / scale, 0.0, 0.0, 1.0])
    expected = 0.1 + oracle.gains.heading_gain * math.atan(oracle.gains.radial_gain * 1.0)
    assert float(oracle.command(outside)) == pytest.approx(expected)


def test_oracle_needs_the_heading():
    task = task_for(compose_config(["env.obs=xy"]))
    with pytest.raises(ValueError, match=r"env\.obs=xy_heading"):
        task.oracle()


def test_evaluate_cli_policy_oracle_prints_metrics(tmp_path):
    out = tmp_path / "oracle"
    result = run_module(
        "circle_agent.evaluate", ["policy=oracle", f"out={out}", "eval.steps=1300"], tmp_path
    )
    assert result.returncode == 0, result.stderr
    metrics = json.loads(result.stdout.strip().splitlines()[-1])
    assert metrics["circling"] and metrics["radius_error"] < ORACLE_RADIUS_ERROR
    assert (out / "eval.json").is_file() and (out / "eval_trajectory.png").is_file()


@pytest.mark.parametrize(
    ("args", "named"),
    [
        (["policy=oracle", "env.obs=xy"], "env.obs=xy_heading"),
        (["policy=robot"], "policy"),
        (["policy=oracle", "checkpoint=x.pt"], "checkpoint"),
    ],
)
def test_evaluate_cli_policy_errors_are_one_line(tmp_path, args, named):
    result = run_module("circle_agent.evaluate", [*args, f"out={tmp_path}"], tmp_path)
    assert result.returncode == 2
    assert named in result.stderr and len(result.stderr.strip().splitlines()) == 1
