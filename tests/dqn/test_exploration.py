"""Exploration modules: schedules, directional bias, smooth Perlin arcs, greedy when asked."""

from __future__ import annotations

import pytest
import torch
from tensordict import TensorDict
from torchrl.envs import ExplorationType, set_exploration_type

from circle_agent.dqn.exploration import episode_epsilon
from circle_agent.tasks.turtlebot.actions import omega_grid
from tests.conftest import compose_config, env_for, exploration_for, q_network_for, task_for


def lag_one_autocorrelation(values: torch.Tensor) -> float:
    values = values.double() - values.double().mean()
    return float((values[1:] * values[:-1]).sum() / (values * values).sum())


def decide(module, episode: torch.Tensor, greedy: int = 3, step: torch.Tensor | None = None):
    batch = episode.shape[0]
    td = TensorDict(
        {
            "action": torch.full((batch,), greedy),
            "episode": episode.reshape(batch, 1),
            "step_count": (torch.zeros(batch, dtype=torch.long) if step is None else step)[:, None],
        },
        batch_size=[batch],
    )
    return module(td)


def test_linear_and_exponential_profiles():
    episodes = torch.tensor([0, 50, 100, 200])
    linear = episode_epsilon(episodes, "linear", 1.0, 0.1, 100)
    torch.testing.assert_close(linear, torch.tensor([1.0, 0.55, 0.1, 0.1]))
    exponential = episode_epsilon(episodes, "exponential", 1.0, 0.1, 100)
    assert exponential[0] == pytest.approx(1.0)
    assert exponential[2] == pytest.approx(0.1 + 0.9 * torch.exp(torch.tensor(-5.0)).item())
    assert torch.all(exponential[1:] < exponential[:-1])


@pytest.mark.parametrize("kind", ["egreedy_episodes", "directional", "perlin"])
def test_applied_epsilon_follows_each_environments_episode(kind):
    cfg = compose_config(
        [
            f"exploration={kind}",
            "exploration.profile=linear",
            "exploration.eps_end=0.0",
            "exploration.episodes=10",
        ]
    )
    module = exploration_for(cfg)
    torch.manual_seed(0)
    # Environments at episodes 0, 5 and 10: epsilon 1, 0.5 and 0.
    episode = torch.tensor([0, 5, 10]).repeat_interleave(4000)
    step = torch.arange(episode.numel()) % 500
    out = decide(module, episode, greedy=3, step=step)
    torch.testing.assert_close(out["epsilon"].squeeze(-1)[::4000], torch.tensor([1.0, 0.5, 0.0]))
    changed = (out["action"] != 3).float().reshape(3, 4000).mean(-1)
    assert float(changed[2]) == 0.0
    assert float(changed[1]) == pytest.approx(0.5 * float(changed[0]), abs=0.05)
    assert float(changed[0]) > 0.5


@pytest.mark.parametrize("kind", ["egreedy_frames", "egreedy_episodes", "directional", "perlin"])
def test_deterministic_exploration_is_greedy(kind):
    module = exploration_for(compose_config([f"exploration={kind}"]))
    with set_exploration_type(ExplorationType.DETERMINISTIC):
        out = decide(module, torch.zeros(500, dtype=torch.long), greedy=7)
    assert torch.all(out["action"] == 7)


@pytest.mark.parametrize(("sign", "greedy"), [(1, 0), (-1, 20)])
def test_directional_bias_draws_one_turning_direction(sign, greedy):
    module = exploration_for(
        compose_config(["exploration=directional", f"exploration.sign={sign}"])
    )
    out = decide(module, torch.zeros(5000, dtype=torch.long), greedy=greedy)  # epsilon 1
    explored = out["action"][out["action"] != greedy]
    omega = omega_grid(-1.0, 1.0, 21)[explored]
    assert explored.numel() > 4000
    assert torch.all(omega * sign >= 0)  # never the other way when exploring
    assert set(explored.unique().tolist()) == set(range(10, 21) if sign > 0 else range(0, 11))


def test_perlin_actions_are_smooth_in_time_and_differ_between_robots():
    module = exploration_for(compose_config(["exploration=perlin"]))
    # Two robots side by side in the batch, 1000 steps of their first episode, epsilon 1.
    actions = [
        decide(module, torch.zeros(2, dtype=torch.long), step=torch.full((2,), t))["action"]
        for t in range(1000)
    ]
    streams = torch.stack(actions, dim=1).double()
    uniform = torch.randint(21, (1000,)).double()
    assert lag_one_autocorrelation(streams[0]) > 0.9
    assert abs(lag_one_autocorrelation(uniform)) < 0.15
    assert abs(torch.corrcoef(streams)[0, 1]) < 0.5  # an independent stream per robot
    assert streams[0].unique().numel() >= 5  # and it does visit many omegas


def test_episode_counter_counts_each_robot_on_its_own():
    env = env_for(compose_config(["env.num_robots=2", "env.max_steps=1000"]))
    td = env.reset()
    assert td["episode"].squeeze(-1).tolist() == [0, 0]
    td["_reset"] = torch.tensor([[True], [False]])
    td = env.reset(td)
    assert td["episode"].squeeze(-1).tolist() == [1, 0]
    td["action"] = torch.tensor([10, 10])
    assert env.step(td)["next", "episode"].squeeze(-1).tolist() == [1, 0]


def test_exploration_state_is_in_the_module_state_dict():
    module = exploration_for(compose_config(["exploration=directional"]))
    state = module.state_dict()
    assert {"eps_init", "eps_end", "eps", "random_actions"} <= set(state)


def test_policy_map_shows_the_greedy_omega_with_the_tangent_heading():
    from circle_agent.dqn.network import q_value_net
    from circle_agent.reporting.policy_maps import policy_map

    cfg = compose_config(["network.layer_norm=null"])  # a plain MLP, its weights set by hand
    q_network = q_network_for(cfg)
    mlp = q_value_net(q_network)
    with torch.no_grad():  # Q = sin(heading) in every action but one: action 15 if sin > 0
        for layer in mlp:
            if isinstance(layer, torch.nn.Linear):
                layer.weight.zero_()
                layer.bias.zero_()
        mlp[0].weight[0, 3] = 1.0  # hidden unit 0 = relu(sin heading)
        mlp[2].weight[0, 0] = 1.0
        mlp[4].weight[15, 0] = 1.0
    omega, note = policy_map(q_network, task_for(cfg), resolution=21, extent=6.0)
    assert note == ", heading tangent to the circle"
    # The counter-clockwise tangent has sin > 0 where x > 0: omega 0.5 there, else index 0.
    assert omega.shape == (21, 21)
    assert (omega[:, 11:] == 0.5).all() and (omega[:, :10] == -1.0).all()


@pytest.mark.parametrize(
    ("eps_init", "eps_end", "annealing"), [(1.0, 0.05, 50_000), (0.9, 0.1, 333)]
)
def test_frame_annealing_is_torchrls_bit_for_bit(eps_init, eps_end, annealing):
    """FrameEGreedyModule.step gives torchrl's epsilon exactly, up to and past the end."""
    from torchrl.modules import EGreedyModule

    from circle_agent.dqn.exploration import FrameEGreedyModule
    from circle_agent.dqn.network import action_spec

    spec = action_spec(compose_config([]).env.n_actions)
    ours, torchrls = (
        module(spec=spec, eps_init=eps_init, eps_end=eps_end, annealing_num_steps=annealing)
        for module in (FrameEGreedyModule, EGreedyModule)
    )
    values = []
    for frames in [1, 255, 0, 7, *[256] * 200]:
        ours.step(frames)
        torchrls.step(frames)
        assert ours.eps.item() == torchrls.eps.item(), frames
        values.append(ours.eps.item())
    assert values[0] < eps_init and values[-1] == pytest.approx(eps_end)  # it did anneal
