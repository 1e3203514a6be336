"""``env.randomize``: the training robots' perturbations, drawn per robot and episode."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from tensordict import TensorDict

from circle_agent.common.options import ConfigError
from circle_agent.run.build import build_learner
from circle_agent.run.config import validate
from circle_agent.tasks.turtlebot.env import MultiRobotEnv
from circle_agent.tasks.turtlebot.perturbations import Randomization
from circle_agent.tasks.turtlebot.rewards import state_reward
from tests.conftest import agent_for, compose_config, env_for, task_for


def test_a_delayed_robot_gets_the_command_of_delay_steps_ago_and_its_first_until_then():
    randomization = Randomization({"delay": 3}, num_robots=3, seed=0)
    randomization.delay[:] = [0, 2, 3]
    got = [randomization.commanded(np.full(3, float(step))) for step in range(6)]
    assert [list(row) for row in got] == [
        [0, 0, 0], [1, 0, 0], [2, 0, 0], [3, 1, 0], [4, 2, 1], [5, 3, 2],
    ]
    randomization.reset(np.array([1]))  # robot 1 starts an episode: its line starts again
    randomization.delay[1] = 2
    assert list(randomization.commanded(np.array([10.0, 10.0, 10.0]))) == [10, 10, 3]


def test_draws_stay_within_their_strengths_and_only_reset_robots_draw_again():
    strengths = {"speed_error": 0.2, "slip": 0.3, "position_noise": 0.1, "delay": 4}
    randomization = Randomization(strengths, num_robots=1000, seed=1)
    assert np.all(np.abs(randomization.speed - 1) <= 0.2) and randomization.speed.std() > 0.05
    assert np.all(np.abs(randomization.turn - 1) <= 0.3)
    assert np.all((randomization.position_std >= 0) & (randomization.position_std <= 0.1))
    assert set(randomization.delay) == {0, 1, 2, 3, 4}
    before = randomization.speed.copy()
    randomization.reset(np.arange(10))
    assert np.all(randomization.speed[10:] == before[10:])
    assert np.all(randomization.speed[:10] != before[:10])


def test_what_is_left_out_draws_nothing_and_changes_nothing():
    randomization = Randomization({"delay": 2}, num_robots=4, seed=0)
    assert np.all(randomization.speed == 1) and np.all(randomization.turn == 1)
    position, heading = np.random.default_rng(0).normal(size=(2, 4, 2))
    sensed_position, sensed_heading = randomization.sensed(position, heading)
    assert sensed_position is position and sensed_heading is heading


def test_the_sensed_position_drifts_linearly_and_is_noised_per_robot():
    randomization = Randomization({"drift": 2.0}, num_robots=2, seed=3)
    zeros = np.zeros((2, 2))
    heading = np.tile([1.0, 0.0], (2, 1))
    for _ in range(500):
        randomization.commanded(np.zeros(2))
    biased, _ = randomization.sensed(zeros, heading)
    rate = np.linalg.norm(randomization.drift_per_step, axis=-1)
    np.testing.assert_allclose(np.linalg.norm(biased, axis=-1), 500 * rate)
    assert np.all(rate <= 2.0 / 1000)
    noisy = Randomization({"position_noise": 0.1, "heading_noise": 0.2}, 2, seed=0)
    noisy.position_std[:] = [0.0, 0.1]
    noisy.heading_std[:] = [0.0, 0.2]
    position, sensed_heading = noisy.sensed(zeros, heading)
    assert np.all(position[0] == 0) and np.all(position[1] != 0)
    np.testing.assert_allclose(np.linalg.norm(sensed_heading, axis=-1), 1.0)
    assert np.allclose(sensed_heading[0], [1, 0]) and not np.allclose(sensed_heading[1], [1, 0])


def test_the_env_drives_each_robot_at_its_speed_and_pays_the_true_state():
    env = MultiRobotEnv(
        4, seed=0, randomize={"speed_error": 0.3, "position_noise": 0.2},
        random_heading=False, start_radius=0.0,
    )
    env.reset()
    straight = TensorDict({"action": torch.zeros(4, 1, dtype=torch.float64)}, batch_size=[4])
    for _ in range(10):
        out = env.step(straight.clone())["next"]
    true = env.physics.robot_positions()
    travelled = np.linalg.norm(true, axis=-1)
    expected = 10 * 0.1 * 0.3 * env.randomization.speed  # steps * dt * v * factor
    np.testing.assert_allclose(travelled, expected, rtol=0.05)
    assert not np.allclose(out["position"].numpy(), true)  # the policy sees noisy positions
    paid = state_reward(env.task.reward, true, env.physics.robot_velocities(), env.task.goals)
    np.testing.assert_allclose(out["reward"].squeeze(-1).numpy(), paid)


def test_training_envs_are_randomised_and_evaluations_are_not():
    cfg = compose_config(["env.randomize.delay=2", "env.randomize.slip=0.1"])
    validate(cfg)
    assert task_for(cfg).randomized == {"delay": 2, "slip": 0.1}
    training = env_for(cfg).base_env
    assert training.randomization.strengths == {"delay": 2.0, "slip": 0.1}
    assert env_for(compose_config([]), evaluation=False).base_env.randomization is None
    rollout = env_for(cfg).rollout(5)  # the TorchRL env steps through it
    assert rollout["next", "observation"].shape == (32, 5, 4)


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        (["env.randomize.delay=-1"], r"env\.randomize\.delay must be >= 0"),
        (["env.randomize.slip=0.1", "env.num_robots=1"], r"env\.num_robots must be >= 2"),
    ],
)
def test_bad_randomisation_is_refused_by_name(overrides, message):
    with pytest.raises(ConfigError, match=message):
        validate(compose_config(overrides))


def test_hindsight_relabelling_refuses_perturbed_sensed_positions():
    cfg = compose_config(["replay_buffer=her", "goal=random", "env.randomize.position_noise=0.1"])
    with pytest.raises(ConfigError, match=r"env\.randomize perturbs"):
        build_learner(cfg, task_for(cfg))
    slip_only = compose_config(["replay_buffer=her", "goal=random", "env.randomize.slip=0.1"])
    assert agent_for(slip_only) is not None  # what the robot does, not what it senses
