"""The commanded circle: the goal frame of the observation, rewards and metrics about
off-centre goals, goals drawn per robot per episode, the hindsight functions."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from circle_agent.common.options import ConfigError
from circle_agent.run.build import build_learner
from circle_agent.tasks.registry import REWARDS
from circle_agent.tasks.turtlebot.goals import CircleGoals
from circle_agent.tasks.turtlebot.metrics import circle_metrics
from circle_agent.tasks.turtlebot.observation import PolicyObservation
from circle_agent.tasks.turtlebot.rewards import (
    InverseErrorReward,
    SparseBandReward,
    TangentialReward,
)
from tests.conftest import compose_config, task_for

GOAL = torch.tensor([2.0, 1.0, -1.0])  # R 2 m about (1, -1)


def state(position, heading, goal=None) -> dict:
    """The robot's state as the step path gives it to the observation."""
    return {"position": position, "heading": heading, "goal": goal}


def test_goal_frame_is_the_position_about_the_centre_over_the_radius_and_the_radius():
    observe = PolicyObservation("xy_heading", 3.0, goal_conditioned=True)
    position, heading = torch.tensor([4.0, -1.0]), torch.tensor([0.0, 1.0])
    expected = torch.tensor([1.5, 0.0, 0.0, 1.0, 2.0 / 3.0])
    assert observe.size == 5
    assert torch.allclose(observe(state(position, heading, GOAL)), expected)
    # The same state about the unit circle at the origin is the same observation.
    unit = torch.tensor([1.0, 0.0, 0.0])
    scaled = observe(state(torch.tensor([1.5, 0.0]), heading, unit))
    assert torch.allclose(scaled[:4], expected[:4])
    with pytest.raises(ValueError, match="needs the goal"):
        observe(state(position, heading))


@pytest.mark.parametrize(
    "observe",
    [
        PolicyObservation("xy_heading", 3.0),
        PolicyObservation("xy", 10.0),
        PolicyObservation("xy_heading", 3.0, goal_conditioned=True),
    ],
    ids=["xy_heading", "xy", "goal_frame"],
)
def test_the_observation_of_numpy_arrays_is_the_torch_one_bit_for_bit(observe):
    # The greedy rollout builds observations in NumPy, the TorchRL env in torch, from
    # float64 physics: both must feed the network the same float32 numbers.
    rng = np.random.default_rng(2)
    position = rng.uniform(-9, 9, (5000, 2))
    heading = rng.normal(size=(5000, 2))
    heading /= np.linalg.norm(heading, axis=-1, keepdims=True)
    goal = np.column_stack([rng.uniform(1, 5, 5000), rng.uniform(-3, 3, (5000, 2))])
    goal = goal.astype(np.float32)
    from_numpy = observe(state(position, heading, goal))
    from_torch = observe(state(*(torch.from_numpy(a) for a in (position, heading, goal)))).numpy()
    assert from_numpy.dtype == np.float32 and from_numpy.shape == (5000, observe.frame_size)
    np.testing.assert_array_equal(from_numpy.view(np.int32), from_torch.view(np.int32))


def test_the_fixed_goal_observes_and_rewards_bit_for_bit_as_without_a_goal():
    generator = torch.Generator().manual_seed(0)
    position = torch.randn(1000, 2, generator=generator) * 4
    velocity = torch.randn(1000, 3, generator=generator)
    heading = torch.nn.functional.normalize(torch.randn(1000, 2, generator=generator), dim=-1)
    goal = torch.tensor([3.0, 0.0, 0.0]).expand(1000, 3)
    observe = PolicyObservation("xy_heading", 3.0)
    assert torch.equal(observe(state(position, heading, goal)), observe(state(position, heading)))
    for reward in (
        TangentialReward(3.0, cap=10.0),
        InverseErrorReward(3.0, cap=2.0, floor=0.3),
        SparseBandReward(3.0),
    ):
        assert torch.equal(reward(position, velocity, goal), reward(position, velocity))


def test_rewards_are_measured_about_an_off_centre_goal():
    # 0.2 m and 0.5 m outside the circle of radius 2 about (1, -1), along +x.
    position = torch.tensor([[3.2, -1.0], [3.5, -1.0], [0.2, 0.0]])
    tangent = torch.tensor([[0.0, 0.3, 0.0], [0.0, 0.3, 0.0], [0.3, 0.0, 0.0]])
    band = SparseBandReward(3.0, band=0.25)(position, None, GOAL)
    assert band.tolist() == [1.0, 0.0, 0.0]  # about the origin the first would be 0
    inverse = InverseErrorReward(3.0, cap=10.0)(position, None, GOAL)
    error_3 = abs(math.hypot(-0.8, 1.0) - 2.0)
    assert torch.allclose(inverse, torch.tensor([5.0, 2.0, 1 / error_3]))
    radial = torch.tensor([[0.3, 0.0, 0.0]] * 3)
    tangential = TangentialReward(3.0, cap=10.0)
    assert torch.allclose(tangential(position[:2], tangent[:2], GOAL), torch.tensor([5.0, 2.0]))
    assert torch.allclose(tangential(position[:2], radial[:2], GOAL), torch.zeros(2))


def test_circling_is_measured_about_the_commanded_circle():
    angle = np.linspace(0, 4 * np.pi, 800)
    positions = np.stack([1 + 2 * np.cos(angle), -1 + 2 * np.sin(angle)], axis=1)
    about = circle_metrics(positions, 2.0, 100, 0.25, 1.0, center=(1.0, -1.0))
    assert about.radius_error < 1e-9 and about.center_offset < 1e-9 and about.circling
    assert about.laps == pytest.approx(2 * 699 / 799)
    origin = circle_metrics(positions, 2.0, 100, 0.25, 1.0)
    assert not origin.circling and origin.center_offset == pytest.approx(math.sqrt(2))


def test_random_goals_keep_the_circle_inside_and_come_from_the_ranges():
    goals = CircleGoals(3.0, random=True, radius_range=(1.0, 5.0), reach=9.0)
    drawn = goals.draw(5000, np.random.RandomState(0))
    assert drawn.dtype == np.float32 and drawn.shape == (5000, 3)
    assert drawn[:, 0].min() >= 1.0 and drawn[:, 0].max() <= 5.0
    assert (np.abs(drawn[:, 1:]).max(axis=1) + drawn[:, 0]).max() <= 9.0 + 1e-5
    assert drawn[:, 1:].std() > 1.5  # centres spread over the arena
    fixed = CircleGoals(2.0, (1.0, -1.0)).draw(4, np.random.RandomState(0))
    assert np.array_equal(fixed, np.tile(np.float32([2.0, 1.0, -1.0]), (4, 1)))


def test_each_robot_keeps_its_goal_until_its_own_episode_restarts():
    cfg = compose_config(["goal=random", "env.num_robots=4"])
    env = task_for(cfg).make_env(seed=3, max_steps=500)
    env.reset()
    base = env.base_env
    before = torch.from_numpy(base.task.goals.copy())
    assert len({tuple(goal.tolist()) for goal in before}) == 4
    base.robots.reset(np.array([False, True, False, False]))
    after = torch.from_numpy(base.task.goals.copy())
    assert torch.equal(after[[0, 2, 3]], before[[0, 2, 3]])
    assert not torch.equal(after[1], before[1])
    rollout = env.rollout(20)
    # Every step's observation and reward are of the goal the data carry.
    task = task_for(cfg)
    next_state = rollout["next"]
    expected = task.observation(
        state(next_state["position"], next_state["heading"], next_state["goal"])
    )
    assert torch.equal(next_state["observation"], expected)


def test_hindsight_functions_give_back_the_envs_own_rewards_and_observations():
    cfg = compose_config(["goal=random", "reward=tangential", "env.num_robots=4"])
    task = task_for(cfg)
    functions = task.goal_functions()
    rollout = task.make_env(seed=1).rollout(30)
    nxt = rollout["next"]
    reward = functions.reward(nxt["position"], nxt[functions.motion_key], nxt["goal"])
    assert torch.equal(reward.unsqueeze(-1), nxt["reward"])
    observed = functions.observe(state(rollout["position"], rollout["heading"], rollout["goal"]))
    assert torch.equal(observed, rollout["observation"])
    achieved, valid = functions.achieved_goal(
        nxt["position"], nxt[functions.motion_key], nxt["goal"]
    )
    assert valid.float().mean() > 0.1  # random omegas: 0.1-0.3 rad/s give radii 1-3 m
    assert torch.equal(achieved[~valid], nxt["goal"][~valid])
    # On the circle it was driving, every step is paid the reward's full value: 10 (the
    # cap) for the tangential reward, 1 for the band.
    on_it = functions.reward(nxt["position"], nxt[functions.motion_key], achieved)
    assert torch.allclose(on_it[valid], torch.tensor(10.0), rtol=1e-4)
    band = REWARDS.build(compose_config(["reward=sparse_band"]).reward, 3.0)
    assert (band(nxt["position"], nxt[functions.motion_key], achieved)[valid] == 1).all()
    radius, centre = achieved[..., 0], achieved[..., 1:]
    assert ((radius[valid] >= 1) & (radius[valid] <= 5)).all()
    assert (centre[valid].abs().amax(-1) + radius[valid] <= task.goals.reach).all()


def test_her_needs_the_goal_in_the_observation():
    with pytest.raises(ConfigError, match="goal in the observation"):
        cfg = compose_config(["replay_buffer=her"])
        build_learner(cfg, task_for(cfg))
    for collector, workers in (("collector=multi", 2), ("collector=ray", 3)):
        cfg = compose_config(
            ["replay_buffer=her", "goal=random", collector, f"collector.num_workers={workers}"]
        )
        buffer = build_learner(cfg, task_for(cfg)).buffer
        assert buffer.num_robots == workers * cfg.env.num_robots  # stacked worker batches


@pytest.mark.parametrize("rollout", ["mujoco", pytest.param("torchrl", marks=pytest.mark.slow)])
def test_held_out_evaluators_measure_about_each_commanded_circle(rollout, tmp_path):
    import matplotlib.image

    from circle_agent.dqn.network import q_value_net
    from tests.conftest import constant_q_network_for

    # omega 0.1 from the origin facing +x: the 3 m circle about (0, 3).
    cfg = compose_config(
        ["goal.held_out=[[3.0,0.0,3.0],[1.5,0.0,0.0]]", f"eval.rollout={rollout}",
         "eval.steps=1400", "eval.window_start=700"]
    )
    network = constant_q_network_for(cfg, 11)
    task = task_for(cfg)
    evaluators = task.held_out_evaluators()
    # The fixed task trains on the 3 m circle about the origin alone: both are outside.
    assert list(evaluators) == ["outside_R3_c0_3", "outside_R1.5_c0_0"]
    evaluations = {}
    for name, evaluator in evaluators.items():
        try:
            evaluations[name] = evaluator(network, q_value_net(network))
        finally:
            evaluator.close()
    results = {name: evaluation.as_dict() for name, evaluation in evaluations.items()}
    picture = task.held_out_figure(evaluations, tmp_path / "held_out.png")
    assert matplotlib.image.imread(picture).shape[:2] == (616, 616)  # 5.6 in at 110 dpi
    on_it = results["outside_R3_c0_3"]
    assert on_it["circling"] and on_it["radius_error"] < 0.05
    assert not results["outside_R1.5_c0_0"]["circling"]
    assert results["outside_R1.5_c0_0"]["center_offset"] == pytest.approx(3.0, abs=0.1)


def test_held_out_goals_must_lie_inside_the_arena():
    with pytest.raises(ConfigError, match=r"goal\.held_out\[1\]"):
        task_for(compose_config(["goal.held_out=[[2,0,0],[4,7,0]]"]))
    with pytest.raises(ConfigError, match=r"goal\.held_out\[0\]"):
        from circle_agent.run.config import validate

        validate(compose_config(["goal.held_out=[[0,1,1]]"]))


def test_a_run_ends_with_its_policy_on_every_held_out_goal(tmp_path):
    from circle_agent.run.trainer import train

    cfg = compose_config(
        ["experiment=goal_her", "collector.total_frames=512", "collector=sync",
         "collector.init_random_frames=256", "eval.interval=512", "eval.steps=300",
         "eval.window_start=100", "logger=none", "train.progress_bar=false"]
    )
    summary = train(cfg, tmp_path)
    assert sorted(summary["held_out"]) == [
        "R1.5_c0_0", "R2.5_c2_-2", "R3.5_c0_0", "R4.5_c-2_2",
        "outside_R0.75_c3_3", "outside_R5.5_c0_0",
    ]
    inside = sum(summary["held_out"][name]["circling"] for name in sorted(summary["held_out"])[:4])
    assert summary["held_out_circling"] == inside
    assert summary["held_out_outside_circling"] == sum(
        summary["held_out"][name]["circling"] for name in sorted(summary["held_out"])[4:]
    )
    assert all("radius_error" in metrics for metrics in summary["held_out"].values())
    assert (tmp_path / "figures" / "held_out.png").stat().st_size > 0
