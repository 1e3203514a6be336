"""The goal face for HER libraries: Gymnasium's checker, and ``compute_reward`` against
the env's own rewards, about drawn and relabelled goals."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from circle_agent.tasks.turtlebot.rewards import InverseErrorReward, TangentialReward

ENV = "circle_agent.tasks.turtlebot.gym_goal_env:circle_agent/TurtleBotGoal-v0"


def test_gymnasium_env_checker_passes():
    check_env(gym.make(ENV).unwrapped, skip_render_check=True)


@pytest.mark.parametrize("reward", [None, InverseErrorReward(3.0, cap=2.0, floor=0.3)])
def test_compute_reward_pays_what_the_env_paid(reward):
    env = gym.make(ENV, **({} if reward is None else {"reward": reward}), start_radius=6.0)
    rng = np.random.default_rng(0)
    achieved, desired, paid = [], [], []
    observation, _ = env.reset(seed=1)
    for _ in range(400):
        observation, step_reward, terminated, truncated, _ = env.step(rng.integers(21))
        achieved.append(observation["achieved_goal"])
        desired.append(observation["desired_goal"])
        paid.append(step_reward)
        if terminated or truncated:
            observation, _ = env.reset()
    achieved, desired, paid = np.array(achieved), np.array(desired), np.array(paid)
    assert len(np.unique(desired[:, 0])) > 1  # several drawn goals
    computed = env.unwrapped.compute_reward(achieved, desired, [{}] * len(paid))
    assert computed.shape == paid.shape
    np.testing.assert_array_equal(computed, paid)
    assert paid.max() > paid.min()  # the test sees the reward change
    # Relabelled: the circle it was on is a goal it achieved.
    relabelled = env.unwrapped.compute_reward(achieved, achieved, None)
    assert (relabelled == env.unwrapped.compute_reward(achieved[:1], achieved[:1], None)).all()
    assert relabelled.min() > 0


def test_rewards_of_the_motion_are_refused():
    with pytest.raises(ValueError, match="reads the motion"):
        gym.make(ENV, reward=TangentialReward(3.0))
