"""The goal face for HER libraries: its bare id, Gymnasium's checker, its spaces, and
``compute_reward`` against the env's own rewards, about drawn and relabelled goals."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import circle_agent  # noqa: F401  (registers the ids)
from circle_agent.tasks.turtlebot.rewards import (
    InverseErrorReward,
    SmoothTangentialReward,
    TangentialReward,
)

ENV = "circle_agent/TurtleBotGoal-v0"
REWARDS = {
    "sparse_band": None,
    "inverse_cap2_floor": InverseErrorReward(3.0, cap=2.0, floor=0.3),
    "tangential": TangentialReward(3.0, cap=10.0),
    "tangential_smooth": SmoothTangentialReward(3.0, cap=10.0, turn_cost=0.5),
}


def drive(env, steps: int, seed: int = 1):
    """``steps`` random omegas from random starts: (observations, rewards, infos)."""
    rng = np.random.default_rng(seed)
    seen, paid, infos = [], [], []
    observation, _ = env.reset(seed=seed)
    for _ in range(steps):
        observation, reward, terminated, truncated, info = env.step(rng.integers(21))
        seen.append(observation)
        paid.append(reward)
        infos.append(info)
        if terminated or truncated:
            observation, _ = env.reset()
    return seen, np.array(paid), infos


def test_the_bare_id_passes_gymnasiums_checker():
    check_env(gym.make(ENV).unwrapped, skip_render_check=True)


@pytest.mark.parametrize("name", REWARDS)
def test_compute_reward_pays_what_the_env_paid(name):
    reward = REWARDS[name]
    env = gym.make(ENV, **({} if reward is None else {"reward": reward}), start_radius=6.0)
    seen, paid, infos = drive(env, 400)
    achieved = np.array([o["achieved_goal"] for o in seen])
    desired = np.array([o["desired_goal"] for o in seen])
    assert len(np.unique(desired[:, 0])) > 1  # several drawn goals
    assert all(env.observation_space.contains(o) for o in seen)
    computed = env.unwrapped.compute_reward(achieved, desired, np.array(infos, dtype=object))
    assert computed.shape == paid.shape
    np.testing.assert_array_equal(computed, paid)
    assert paid.max() > paid.min()  # the test sees the reward change
    one = env.unwrapped.compute_reward(achieved[0], desired[0], infos[0])
    assert one.shape == () and one == paid[0]
    # Relabelled with the circle it drove, a step is paid the reward's full value.
    own = (achieved != desired).any(-1)
    assert own.sum() > 10
    relabelled = env.unwrapped.compute_reward(achieved, achieved, infos)[own]
    full = {"sparse_band": 1.0, "inverse_cap2_floor": 2.0, "tangential": 10.0}
    if name in full:
        np.testing.assert_allclose(relabelled, full[name], rtol=1e-4)
    else:  # less the turn's cost
        omega = np.array([i["velocity"][2] for i in infos])[own]
        np.testing.assert_allclose(relabelled, 10.0 * (1 - 0.5 * omega**2), rtol=1e-4)


def test_compute_reward_measures_about_the_desired_circle_from_the_state():
    env = gym.make(ENV).unwrapped
    # On the 3 m circle about (5, 5), driving along it: its own circle pays, the 3 m
    # circle about the origin (9.4 m away) does not.
    info = {"position": np.array([8.0, 5.0]), "velocity": np.array([0.0, 0.3, 0.1])}
    assert env.compute_reward(np.array([3.0, 5.0, 5.0]), np.array([3.0, 5.0, 5.0]), info) == 1
    assert env.compute_reward(np.array([3.0, 5.0, 5.0]), np.array([3.0, 0.0, 0.0]), info) == 0
    with pytest.raises(ValueError, match="copy_info_dict=True"):
        env.compute_reward(np.zeros((2, 3)), np.zeros((2, 3)), [{}, {}])


def test_sb3_her_trains_on_the_goal_face():
    sb3 = pytest.importorskip("stable_baselines3")
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    env = gym.make(ENV, reward=REWARDS["tangential"], max_steps=50)
    sb3_check_env(env.unwrapped, warn=False)
    model = sb3.DQN(
        "MultiInputPolicy",
        env,
        replay_buffer_class=sb3.HerReplayBuffer,
        replay_buffer_kwargs=dict(n_sampled_goal=4, goal_selection_strategy="future",
                                  copy_info_dict=True),
        learning_starts=100,
        batch_size=32,
        seed=0,
        device="cpu",
    )
    model.learn(400)
    assert model.num_timesteps == 400 and model._n_updates > 0
    batch = model.replay_buffer.sample(64)
    assert batch.rewards.shape == (64, 1) and bool(batch.rewards.max() > 0)
