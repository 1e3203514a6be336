"""The Gymnasium face of the task: Gymnasium's checker, and the same physics and
reward as the dm_control task."""

from __future__ import annotations

import json
import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from circle_agent.tasks.turtlebot import domain as turtlebot
from circle_agent.tasks.turtlebot.actions import omega_grid
from circle_agent.tasks.turtlebot.observation import OBSERVATION_MODES

ENV = "circle_agent.tasks.turtlebot.gym_env:circle_agent/TurtleBotCircle-v0"


@pytest.mark.parametrize(
    "kwargs",
    [{"discrete": False}, *({"obs": mode, "history": 3} for mode in OBSERVATION_MODES)],
)
def test_gymnasium_env_checker_passes(kwargs):
    env = gym.make(ENV, **kwargs)
    check_env(env.unwrapped, skip_render_check=True)


@pytest.mark.parametrize("discrete", [True, False])
def test_same_trajectory_as_the_dm_control_task(discrete):
    rng = np.random.default_rng(0)
    indices = rng.integers(0, 21, size=200)
    omegas = omega_grid(-1.0, 1.0, 21).numpy()[indices]
    env = gym.make(ENV, discrete=discrete)
    env.reset(seed=0)
    reference = turtlebot.load()
    reference.reset()
    for index, omega in zip(indices, omegas, strict=True):
        _, reward, *_ = env.step(index if discrete else np.array([omega]))
        timestep = reference.step([omega])
        np.testing.assert_array_equal(
            env.unwrapped.physics.robot_position(), reference.physics.robot_position()
        )
        assert reward == timestep.reward


def test_observation_termination_and_truncation():
    env = gym.make(ENV, obs="xy_heading", max_steps=30)
    obs, _ = env.reset(seed=0)
    np.testing.assert_allclose(obs, [0.0, 0.0, 1.0, 0.0], atol=1e-9)
    ends = []
    for _ in range(30):
        obs, _, terminated, truncated, info = env.step(10)  # omega 0: straight on
        ends.append(terminated or truncated)
    assert truncated and not terminated and ends.index(True) == 29
    # The policy's float32 observation of the float64 position.
    np.testing.assert_allclose(obs[:2], info["position"] / 3.0, rtol=1e-6)
    leaving = gym.make(ENV, max_steps=1000)
    leaving.reset(seed=0)
    for _ in range(400):
        *_, terminated, truncated, info = leaving.step(10)
        if terminated or truncated:
            break
    assert terminated and info["position"][0] > 10.0


def test_xy_history_holds_the_last_positions():
    env = gym.make(ENV, obs="xy_history", history=3, random_heading=False)
    obs, info = env.reset(seed=0)
    seen = [info["position"]] * 3
    np.testing.assert_allclose(obs, np.concatenate(seen) / 3.0, atol=1e-7)
    for _ in range(4):
        obs, *_, info = env.step(15)  # omega 0.5: a turn, so x and y both move
        seen = [*seen[1:], info["position"]]
        np.testing.assert_allclose(obs, np.concatenate(seen) / 3.0, rtol=1e-6, atol=1e-7)
    assert obs.shape == (6,) and abs(obs[5]) > 0


def test_xy_displacement_reads_the_heading_from_two_positions():
    """A physics fact: the step between two positions over v * dt is the unit vector of
    the direction the robot drove in; straight ahead from the origin facing +x, (1, 0)."""
    env = gym.make(ENV, obs="xy_displacement", random_heading=False)
    obs, info = env.reset(seed=0)
    np.testing.assert_allclose(obs, [*info["position"] / 3.0, 0.0, 0.0], atol=1e-7)
    previous = info["position"]
    for _ in range(5):
        obs, *_, info = env.step(10)  # omega 0: straight on
        np.testing.assert_allclose(obs[:2], info["position"] / 3.0, rtol=1e-6, atol=1e-7)
        np.testing.assert_allclose(obs[2:], (info["position"] - previous) / 0.03, atol=1e-4)
        previous = info["position"]
    np.testing.assert_allclose(obs[2:], [1.0, 0.0], atol=0.02)
    for _ in range(20):
        obs, *_ = env.step(20)  # omega 1 rad/s: the step turns with the heading
    assert np.linalg.norm(obs[2:]) == pytest.approx(1.0, abs=0.02) and abs(obs[3]) > 0.1


def test_random_heading_follows_the_reset_seed():
    env = gym.make(ENV, random_heading=True)
    first = env.reset(seed=5)[0]
    assert np.array_equal(first, env.reset(seed=5)[0])
    assert not np.array_equal(first, env.reset(seed=6)[0])


def test_torchrl_gymenv_can_use_it():
    from torchrl.envs import GymEnv
    from torchrl.envs.utils import check_env_specs

    import circle_agent  # noqa: F401  (registers the id)

    env = GymEnv("circle_agent/TurtleBotCircle-v0")
    check_env_specs(env)
    assert env.rollout(5)["observation"].shape == (5, 4)


_HEAVY = ("torch", "dm_control", "mujoco", "gymnasium")


@pytest.mark.parametrize("gymnasium_first", [False, True])
def test_import_circle_agent_registers_the_bare_id_and_stays_light(gymnasium_first):
    """In a fresh interpreter: the package import loads no heavy library, and
    ``gymnasium.make`` of the bare id works whether Gymnasium comes after or before."""
    code = f"""
import importlib.util, json, sys
{"import gymnasium" if gymnasium_first else ""}
import circle_agent
importlib.util.find_spec("gymnasium")  # a probe (torchrl makes one) leaves the hook in place
loaded = sorted({{m.split(".")[0] for m in sys.modules}} & set({_HEAVY!r}))
import gymnasium
env = gymnasium.make("circle_agent/TurtleBotCircle-v0", obs="xy")
obs, _ = env.reset(seed=0)
print(json.dumps({{"loaded": loaded, "obs": obs.tolist(), "n": int(env.action_space.n)}}))
"""
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=120
    )
    result = json.loads(out.stdout.strip().splitlines()[-1])
    assert result["loaded"] == (["gymnasium"] if gymnasium_first else [])
    assert result["obs"] == [0.0, 0.0] and result["n"] == 21
