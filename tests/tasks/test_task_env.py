"""The TorchRL adaptation: action grid, reward transform, observation, specs."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch
from tensordict import TensorDict
from torchrl.envs.utils import check_env_specs

from circle_agent.run.config import CONF_DIR
from circle_agent.tasks.turtlebot.actions import DiscreteOmegaAction, omega_grid
from tests.conftest import ONE_ROBOT_FROM_THE_ORIGIN, compose_config, env_for, task_for


def test_action_grid_is_exactly_the_reports_grid():
    grid = omega_grid(-1.0, 1.0, 21).tolist()
    assert grid == [round(-1.0 + 0.1 * i, 1) for i in range(21)]
    assert grid[10] == 0.0 and grid[11] == 0.1  # the target circle's omega, exactly


def test_action_transform_maps_index_to_omega():
    transform = DiscreteOmegaAction(-1.0, 1.0, 21)
    td = TensorDict({"action": torch.tensor([0, 10, 11, 20])}, batch_size=[4])
    omega = transform.inv(td)["action"]
    assert omega.shape == (4, 1)
    assert omega.squeeze(-1).tolist() == [-1.0, 0.0, 0.1, 1.0]


def test_env_exposes_a_categorical_action_and_drives_the_chosen_omega():
    env = env_for(compose_config(ONE_ROBOT_FROM_THE_ORIGIN))
    spec = env.action_spec
    assert type(spec).__name__ == "Categorical" and spec.space.n == 21 and spec.shape == ()
    td = env.reset()
    for _ in range(20):
        td["action"] = torch.tensor(15)  # omega = 0.5
        td = env.step(td)["next"]
    assert float(td["velocity"][2]) == pytest.approx(0.5, rel=0.02)


def _options(group: str) -> list[list[str]]:
    return [[f"{group}={path.stem}"] for path in sorted((Path(CONF_DIR) / group).glob("*.yaml"))]


OPTIONS = [
    [],
    ONE_ROBOT_FROM_THE_ORIGIN,
    ["env.obs=xy"],
    ["env.obs=xy_history", "env.history=3"],
    [*ONE_ROBOT_FROM_THE_ORIGIN, "env.obs=xy_history"],
    ["env.obs=xy_displacement"],
    [*ONE_ROBOT_FROM_THE_ORIGIN, "env.obs=xy_displacement"],
    ["env.random_heading=false"],
    ["env.n_actions=5", "env.omega_min=-0.5"],
    *_options("env"),
    *_options("reward"),
    *_options("experiment"),
]
"""Every option that changes the environment: its own and each reward and preset."""


@pytest.mark.parametrize("overrides", OPTIONS, ids=lambda o: ",".join(o) or "default")
def test_check_env_specs_passes(overrides):
    env = env_for(compose_config(overrides), seed=0)
    check_env_specs(env)


@pytest.mark.parametrize(("overrides", "scale"), [([], 3.0), (["env.position_scale=10"], 10.0)])
def test_observation_is_scaled_position_and_heading(overrides, scale):
    env = env_for(compose_config(overrides))
    td = env.rollout(30)
    expected = torch.cat([td["next", "position"] / scale, td["next", "heading"]], dim=-1)
    torch.testing.assert_close(td["next", "observation"], expected)
    xy = env_for(compose_config(["env.obs=xy"])).rollout(5)
    assert xy["observation"].shape[-1] == 2


@pytest.mark.parametrize("robots", [32, 1])
def test_xy_history_is_the_last_positions_oldest_first_and_no_heading(robots):
    k = 4
    cfg = compose_config(["env.obs=xy_history", f"env.history={k}", f"env.num_robots={robots}"])
    env = env_for(cfg, seed=1)
    assert env.observation_spec["observation"].shape[-1] == 2 * k
    assert task_for(cfg).observation_size == 2 * k
    td = env.rollout(12)
    if robots > 1:
        td = td[0]  # one robot's path: the batch is first, then time
    path = torch.cat([td["position"][:1], td["next", "position"]]) / 3.0  # [T + 1, 2]
    for t in range(len(td)):
        # Before the start, the start position repeats (CatFrames' "same" padding).
        window = [path[max(t + 1 - lag, 0)] for lag in range(k - 1, -1, -1)]
        torch.testing.assert_close(td["next", "observation"][t], torch.cat(window))
    # Position only: with a random start heading, a heading column would not be the
    # cos/sin pair of the steps.
    first = td["observation"][0].reshape(k, 2)
    torch.testing.assert_close(first, path[0].expand(k, 2))


@pytest.mark.parametrize("robots", [32, 1])
def test_xy_heading_history_is_the_last_poses_oldest_first(robots):
    k = 3
    cfg = compose_config(["env.obs=xy_heading_history", f"env.history={k}",
                          f"env.num_robots={robots}"])
    env = env_for(cfg, seed=2)
    assert env.observation_spec["observation"].shape[-1] == 4 * k == task_for(cfg).observation_size
    td = env.rollout(10)
    if robots > 1:
        td = td[0]
    def path(key: str) -> torch.Tensor:  # [T + 1, 2], the start state first
        return torch.cat([td[key][:1], td["next", key]])

    poses = torch.cat([path("position") / 3.0, path("heading")], dim=-1)
    for t in range(len(td)):
        window = [poses[max(t + 1 - lag, 0)] for lag in range(k - 1, -1, -1)]
        torch.testing.assert_close(td["next", "observation"][t], torch.cat(window))
    # Each frame's heading is a unit vector: the cos and sin of one angle.
    frames = td["next", "observation"].reshape(-1, k, 4)
    torch.testing.assert_close(frames[..., 2:].norm(dim=-1), torch.ones(len(td), k))


@pytest.mark.parametrize("robots", [32, 1])
def test_xy_displacement_is_the_position_and_the_step_from_the_last(robots):
    cfg = compose_config(["env.obs=xy_displacement", f"env.num_robots={robots}"])
    env = env_for(cfg, seed=1)
    assert env.observation_spec["observation"].shape[-1] == 4 == task_for(cfg).observation_size
    td = env.rollout(12)
    if robots > 1:
        td = td[0]
    path = torch.cat([td["position"][:1], td["next", "position"]])  # [T + 1, 2] (m)
    torch.testing.assert_close(td["observation"][0], torch.cat([path[0] / 3.0, torch.zeros(2)]))
    for t in range(len(td)):
        step = (path[t + 1] - path[t]) / 0.03  # over v * dt: the direction driven
        expected = torch.cat([path[t + 1] / 3.0, step])
        torch.testing.assert_close(td["next", "observation"][t], expected, rtol=1e-4, atol=1e-4)
        assert step.norm() == pytest.approx(1.0, abs=0.02)


def test_xy_history_refuses_a_goal_in_the_observation():
    from circle_agent.common.options import ConfigError

    with pytest.raises(ConfigError, match=r"env\.obs"):
        task_for(compose_config(["experiment=goal_her", "env.obs=xy_history"]))


def test_reward_is_the_configured_variant():
    cfg = compose_config(["reward=inverse_cap2_floor"])
    td = env_for(cfg).rollout(50)
    expected = task_for(cfg).reward(td["next", "position"].double()).float().unsqueeze(-1)
    torch.testing.assert_close(td["next", "reward"], expected)
    assert td["next", "reward"].dtype == torch.float32


def test_episode_is_truncated_at_max_steps():
    env = env_for(compose_config([*ONE_ROBOT_FROM_THE_ORIGIN, "env.max_steps=40"]))
    td = env.rollout(100, break_when_any_done=True)
    assert td.shape == (40,)
    assert td["next", "truncated"][-1].item() and not td["next", "terminated"][-1].item()
    assert td["next", "step_count"][-1].item() == 40
    assert td["next", "episode_reward"][-1].item() == pytest.approx(
        td["next", "reward"].sum().item(), rel=1e-5
    )


def test_leaving_the_arena_terminates():
    env = env_for(compose_config([*ONE_ROBOT_FROM_THE_ORIGIN, "env.max_steps=1000"]))
    td = env.reset()
    steps = []
    while True:
        td["action"] = torch.tensor(10)  # omega = 0: straight out of the arena
        td = env.step(td)
        steps.append(td)
        if td["next", "done"].item():
            break
        td = td["next"]
    last = steps[-1]["next"]
    assert last["terminated"].item() and not last["truncated"].item()
    assert last["position"][0].item() > 10.0
    assert len(steps) < 400


def test_an_evaluation_too_short_for_a_lap_is_warned_about_once(capsys, monkeypatch):
    """A lap of the 3 m circle at 0.3 m/s is 628 steps: 600 steps with the window from step
    500 cannot pass the circling test, and the user is told what would."""
    import circle_agent.tasks.turtlebot.task as task_module

    monkeypatch.setattr(task_module, "_WARNED", set())
    task_for(compose_config(["eval.steps=600"]))
    task_for(compose_config(["eval.steps=600"]))
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1
    assert "eval.steps=600" in err[0] and "628 steps" in err[0] and ">= 1129" in err[0]
    task_for(compose_config(["eval.steps=1129"]))
    task_for(compose_config(["eval.steps=1500", "env.radius=5", "eval.window_start=0"]))
    assert capsys.readouterr().err == ""  # 1129 steps hold a lap; 1500 a lap of 5 m (1048)
