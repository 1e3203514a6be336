"""The direct MuJoCo evaluation rollout drives exactly what TorchRL's ``env.rollout`` drives."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from torchrl.modules import MLP

from circle_agent.dqn.network import q_value_net
from circle_agent.tasks.turtlebot.greedy_rollout import GreedyRollout, layer_calls
from circle_agent.tasks.turtlebot.observation import OBSERVATION_MODES
from tests.conftest import compose_config, constant_q_network_for, q_network_for, task_for

STRAIGHT_AHEAD = 10
"""Index of omega = 0 on the default 21-value grid."""


def both_evaluations(overrides: list[str], network=None):
    torch.manual_seed(3)
    direct_cfg = compose_config([*overrides, "eval.rollout=mujoco"])
    torchrl_cfg = compose_config([*overrides, "eval.rollout=torchrl"])
    network = network or q_network_for(direct_cfg)
    evaluations = []
    for cfg in (direct_cfg, torchrl_cfg):
        evaluator = task_for(cfg).make_evaluator()
        try:
            evaluations.append(evaluator(network, q_value_net(network)))
        finally:
            evaluator.close()
    return evaluations


@pytest.mark.parametrize(
    "overrides",
    [
        *([f"env.obs={mode}", "env.history=3"] for mode in OBSERVATION_MODES),
        # The goal frame: about an off-centre circle, divided by its radius.
        ["goal.in_observation=true", "goal.radius=2.5", "goal.center=[1.0,-0.5]"],
    ],
    ids=[*OBSERVATION_MODES, "goal_frame"],
)
def test_same_trajectory_return_and_metrics(overrides):
    direct, reference = both_evaluations([*overrides, "eval.steps=400"])
    assert direct.trajectory.shape == (401, 2)
    # Every action is the same: the float64 path, rounded as DoubleToFloat
    # rounds it, is the TorchRL path bit for bit.
    assert reference.trajectory.dtype == np.float32
    np.testing.assert_array_equal(direct.trajectory.astype(np.float32), reference.trajectory)
    np.testing.assert_array_equal(direct.headings.astype(np.float32), reference.headings)
    # A random network turns: the path is not a straight line.
    assert np.ptp(direct.headings[:, 0]) > 0.1
    assert direct.episode_return == pytest.approx(reference.episode_return, rel=1e-5)
    assert direct.as_dict() == pytest.approx(reference.as_dict(), rel=1e-5)


def test_leaving_the_arena_ends_both_rollouts_at_the_same_step():
    cfg = compose_config(["eval.steps=600"])
    direct, reference = both_evaluations(
        ["eval.steps=600"], network=constant_q_network_for(cfg, STRAIGHT_AHEAD)
    )
    # 10 m at 0.3 m/s: 333 steps and a few until the robot is past x = 10.
    assert 330 < len(direct.trajectory) - 1 < 600
    assert direct.trajectory[-1, 0] > 10.0
    np.testing.assert_array_equal(direct.trajectory.astype(np.float32), reference.trajectory)


def test_direct_rollout_reports_leaving_the_arena():
    cfg = compose_config(["eval.steps=600"])
    task = task_for(cfg)
    rollout = GreedyRollout(
        task.robot_kwargs(evaluation=True), task.action_values, task.observation
    )
    try:
        path = rollout(q_value_net(constant_q_network_for(cfg, STRAIGHT_AHEAD)), 600)
        assert path.left_arena
        assert len(path.rewards) == len(path.positions) - 1
        # omega 0.1: the R = 3 m circle
        turning = rollout(q_value_net(constant_q_network_for(cfg, 11)), 600)
    finally:
        rollout.close()
    assert not turning.left_arena
    assert len(turning.positions) == 601
    # From the origin facing +x, turning left at v / omega = 3 m: centre (0, 3).
    radii = np.linalg.norm(turning.positions - np.array([0.0, 3.0]), axis=1)
    assert radii[100:].mean() == pytest.approx(3.0, abs=0.05)


@pytest.mark.parametrize("activation", [torch.nn.ReLU, torch.nn.Tanh, torch.nn.ELU])
@pytest.mark.parametrize("layer_norm", [False, True])
def test_layer_calls_give_the_networks_numbers_exactly(activation, layer_norm):
    torch.manual_seed(0)
    norm = {"norm_class": torch.nn.LayerNorm, "norm_kwargs": {"normalized_shape": 100}}
    network = MLP(in_features=4, out_features=21, num_cells=[100, 100],
                  activation_class=activation, **(norm if layer_norm else {}))
    if layer_norm:  # LayerNorm's own parameters away from their identity start
        with torch.no_grad():
            for layer in network:
                if isinstance(layer, torch.nn.LayerNorm):
                    layer.weight.uniform_(0.5, 1.5)
                    layer.bias.uniform_(-0.5, 0.5)
    calls = layer_calls(network)
    assert calls is not network
    for x in (torch.randn(4), torch.randn(7, 4)):
        assert torch.equal(calls(x), network(x))
    with torch.no_grad():  # the calls read the parameters as they are at each call
        network[0].weight.mul_(2.0)
    assert torch.equal(calls(x), network(x))


def test_layer_calls_leave_other_modules_and_hooked_ones_alone():
    dropout = torch.nn.Sequential(torch.nn.Linear(4, 8), torch.nn.Dropout(0.5))
    assert layer_calls(dropout) is dropout
    hooked = torch.nn.Sequential(torch.nn.Linear(4, 8), torch.nn.ReLU())
    hooked[1].register_forward_hook(lambda module, args, out: out * 0)
    assert layer_calls(hooked) is hooked
    function = torch.nn.functional.relu
    assert layer_calls(function) is function
