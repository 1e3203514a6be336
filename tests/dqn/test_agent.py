"""The DQN pieces: network shape, loss against a hand computation, target updates."""

from __future__ import annotations

import pytest
import torch
from tensordict import TensorDict
from torchrl.envs import ExplorationType, set_exploration_type

from circle_agent.dqn.egreedy_policy import make_exploration_policy
from tests.conftest import agent_for, compose_config, exploration_for, q_network_for


def random_batch(n: int, obs_dim: int, n_actions: int, seed: int = 0) -> TensorDict:
    g = torch.Generator().manual_seed(seed)
    return TensorDict(
        {
            "observation": torch.randn(n, obs_dim, generator=g),
            "action": torch.randint(n_actions, (n,), generator=g),
            "next": {
                "observation": torch.randn(n, obs_dim, generator=g),
                "reward": torch.rand(n, 1, generator=g),
                "done": torch.rand(n, 1, generator=g) < 0.3,
                "terminated": torch.zeros(n, 1, dtype=torch.bool),
            },
        },
        batch_size=[n],
    )


@pytest.mark.parametrize(
    ("overrides", "sizes"), [([], [4, 100, 100, 21]), (["experiment=report"], [2, 100, 100, 21])]
)
def test_q_network_layers(overrides, sizes):
    q = q_network_for(compose_config(overrides))
    linears = [m for m in q.modules() if isinstance(m, torch.nn.Linear)]
    assert [linears[0].in_features] + [m.out_features for m in linears] == sizes


@pytest.mark.parametrize("fast", [False, True])
@pytest.mark.parametrize("double", [False, True])
def test_dqn_loss_matches_a_hand_computation(double, fast):
    loss_group = "loss=double_dqn" if double else "loss=dqn"
    cfg = compose_config([loss_group, "loss.gamma=0.9", f"loss.fast={str(fast).lower()}"])
    agent = agent_for(cfg)
    # Make the target net differ from the online net.
    with torch.no_grad():
        for p in agent.loss.target_value_network_params.values(True, True):
            p.add_(0.1 * torch.randn_like(p))
    batch = random_batch(64, 4, 21)
    batch["next", "terminated"] = batch["next", "done"].clone()  # some terminal steps
    loss = agent.loss(batch.clone())["loss"]

    mlp = agent.q_network.module[0]
    q = mlp(batch["observation"]).gather(-1, batch["action"].unsqueeze(-1)).squeeze(-1)
    with agent.loss.target_value_network_params.to_module(agent.q_network):
        q_target_next = mlp(batch["next", "observation"])
    if double:
        next_action = mlp(batch["next", "observation"]).argmax(-1, keepdim=True)
        next_value = q_target_next.gather(-1, next_action).squeeze(-1)
    else:
        next_value = q_target_next.max(-1).values
    not_terminal = (~batch["next", "terminated"]).squeeze(-1).float()
    target = batch["next", "reward"].squeeze(-1) + 0.9 * not_terminal * next_value
    expected = ((q - target.detach()) ** 2).mean()
    torch.testing.assert_close(loss, expected)


def test_soft_update_moves_the_target_by_tau():
    cfg = compose_config(["loss.tau=0.1"])
    agent = agent_for(cfg)
    online = agent.loss.value_network_params.detach().clone()
    target_before = agent.loss.target_value_network_params.detach().clone()
    with torch.no_grad():
        for p in agent.loss.value_network_params.values(True, True):
            p.add_(1.0)
    agent.target_updater.step()
    expected = target_before.apply(lambda t, o: 0.9 * t + 0.1 * (o + 1.0), online)
    after = agent.loss.target_value_network_params.detach()
    for key in expected.keys(True, True):
        torch.testing.assert_close(after[key], expected[key])


def test_hard_update_copies_every_interval():
    agent = agent_for(compose_config(["loss.target_update=hard", "loss.hard_update_interval=3"]))
    with torch.no_grad():
        for p in agent.loss.value_network_params.values(True, True):
            p.add_(1.0)
    key = next(iter(agent.loss.value_network_params.keys(True, True)))
    for _ in range(2):
        agent.target_updater.step()
        assert not torch.equal(
            agent.loss.target_value_network_params[key], agent.loss.value_network_params[key]
        )
    agent.target_updater.step()
    torch.testing.assert_close(
        agent.loss.target_value_network_params[key], agent.loss.value_network_params[key].detach()
    )


def test_update_reduces_the_loss_on_a_fixed_batch():
    agent = agent_for(compose_config(["optim.lr=0.01"]))
    batch = random_batch(128, 4, 21)
    first = agent.update(batch)
    for _ in range(50):
        last = agent.update(batch)
    assert last < first
    # The loss leaves each sample's squared TD error for a prioritized buffer.
    assert batch["td_error"].shape == (128, 1) and (batch["td_error"] >= 0).all()


def test_egreedy_explores_only_under_random_exploration():
    cfg = compose_config(["exploration.eps_init=1.0", "exploration.eps_end=1.0"])
    agent = agent_for(cfg)
    policy = make_exploration_policy(agent.q_network, exploration_for(cfg))
    obs = TensorDict({"observation": torch.randn(500, 4)}, batch_size=[500])
    greedy = agent.q_network(obs.clone())["action"]
    with set_exploration_type(ExplorationType.DETERMINISTIC):
        assert torch.equal(policy(obs.clone())["action"], greedy)
    with set_exploration_type(ExplorationType.RANDOM):
        explored = policy(obs.clone())["action"]
    assert (explored != greedy).float().mean() > 0.8
    assert explored.unique().numel() == 21


def test_epsilon_anneals_linearly_in_frames():
    cfg = compose_config(
        ["exploration.eps_init=1.0", "exploration.eps_end=0.1", "exploration.annealing_frames=1000"]
    )
    module = exploration_for(cfg)
    module.step(500)
    assert float(module.eps) == pytest.approx(0.55, abs=1e-4)
    module.step(5000)
    assert float(module.eps) == pytest.approx(0.1, abs=1e-6)


@pytest.mark.slow  # torch.compile of the loss takes a minute or more here
def test_compiled_updates_follow_the_eager_ones():
    """``optim.compile=true`` computes the same loss, TD errors and steps as eager mode."""
    agents = []
    for compiled in (False, True):
        torch.manual_seed(0)
        agents.append(agent_for(compose_config([f"optim.compile={str(compiled).lower()}"])))
    eager, compiled = agents
    assert eager.loss_fn is None and compiled.loss_fn is not None
    for seed in range(3):
        batches = [random_batch(256, 4, 21, seed=seed) for _ in agents]
        losses = [agent.update(batch) for agent, batch in zip(agents, batches, strict=True)]
        torch.testing.assert_close(losses[1], losses[0], rtol=1e-5, atol=1e-6)
        # LayerNorm's division by each row's spread carries the compiled graph's other
        # order of operations into the TD errors at about 1e-5 of their size.
        torch.testing.assert_close(batches[1]["td_error"], batches[0]["td_error"],
                                   rtol=1e-4, atol=1e-4)
    for key, value in eager.loss.value_network_params.items(True, True):
        torch.testing.assert_close(compiled.loss.value_network_params[key], value, atol=1e-4,
                                   rtol=1e-4)
    for key, value in eager.loss.target_value_network_params.items(True, True):
        torch.testing.assert_close(compiled.loss.target_value_network_params[key], value,
                                   atol=1e-4, rtol=1e-4)


@pytest.mark.parametrize(
    ("overrides", "expected"),
    [
        (["optim.lr_decay_frames=1000"], {0: 0.01, 500: 0.0055, 1000: 0.001, 5000: 0.001}),
        ([], {0: 0.01, 1000: 0.0055, 2000: 0.001}),  # over the budget of 2000 frames
    ],
)
def test_the_learning_rate_decays_linearly_in_frames_then_holds(overrides, expected):
    from circle_agent.dqn.agent import scheduled_lr

    optim = compose_config(["optim.lr=0.01", "optim.lr_end=0.001", *overrides]).optim
    for frames, lr in expected.items():
        assert scheduled_lr(optim, frames, budget=2000) == pytest.approx(lr), frames
    constant = compose_config(["optim.lr=0.01", "optim.lr_end=null"]).optim  # no schedule
    assert scheduled_lr(constant, 1500, budget=2000) == 0.01


def test_a_run_ends_its_learning_rate_schedule_at_lr_end(tmp_path):
    from circle_agent.common.scalars import SCALARS_CSV, read_scalars
    from circle_agent.run.checkpoint import CHECKPOINT_DIR, LATEST, load_components
    from circle_agent.run.trainer import train
    from tests.conftest import TINY_RUN

    cfg = compose_config([*TINY_RUN, "logger=none", "optim.lr=0.01", "optim.lr_end=0.002"])
    train(cfg, tmp_path / "run")
    agent = agent_for(cfg)
    load_components(tmp_path / "run" / CHECKPOINT_DIR / LATEST, optimizer=agent.optimizer)
    assert agent.optimizer.param_groups[0]["lr"] == pytest.approx(0.002)  # at the budget
    logged = [value for _, value in read_scalars(tmp_path / "run" / SCALARS_CSV)["train/lr"]]
    assert len(logged) >= 2 and all(0.002 <= lr < 0.01 for lr in logged)
    assert logged == sorted(logged, reverse=True)


def test_a_differences_first_layer_sees_the_step_between_stacked_positions():
    """``network.difference_gain=g`` on 3 stacked positions: the first layer's response
    equals a random layer's on ``[p3, g (p3 - p2), g (p2 - p1)]``."""
    from circle_agent.dqn.network import differences_map, q_value_net

    overrides = ["env.obs=xy_history", "env.history=3"]
    torch.manual_seed(0)
    plain = q_value_net(q_network_for(compose_config(overrides)))[0]
    torch.manual_seed(0)
    cfg = compose_config([*overrides, "network.difference_gain=100"])
    first = q_value_net(q_network_for(cfg))[0]
    p1, p2, p3 = torch.tensor([1.0, 0.5]), torch.tensor([1.01, 0.5]), torch.tensor([1.01, 0.51])
    stacked = torch.cat([p1, p2, p3])
    features = torch.cat([p3, 100 * (p3 - p2), 100 * (p2 - p1)])
    torch.testing.assert_close(first(stacked), plain(features), atol=1e-4, rtol=1e-4)
    assert first.weight.requires_grad  # it trains as usual
    with pytest.raises(ValueError, match="stacked"):
        differences_map(4 + 1, 100.0)
    with pytest.raises(ValueError, match=r"network\.difference_gain"):
        agent_for(compose_config(["network.difference_gain=100"]))  # position and heading


@pytest.mark.parametrize("fast", [True, False])
def test_ema_averages_the_online_network_after_each_learn(fast):
    from torchrl.data import LazyTensorStorage, TensorDictReplayBuffer

    cfg = compose_config([f"loss.fast={fast}", "optim.ema=0.1", "optim.updates_per_batch=4",
                          "loss.n_steps=1"])
    agent = agent_for(cfg)
    buffer = TensorDictReplayBuffer(storage=LazyTensorStorage(512), batch_size=32)
    buffer.extend(random_batch(512, 4, 21))

    def online() -> list[torch.Tensor]:
        return [p.detach().clone() for p in agent.q_network.parameters()]

    agent.learn(buffer, 4)
    first = online()
    averaged = list(agent.policy_network.parameters())
    assert all(torch.equal(a, o) for a, o in zip(averaged, first, strict=True))  # a copy
    agent.learn(buffer, 4)
    weight = 1 - 0.9**4  # four steps of 0.1
    for a, f, o in zip(agent.policy_network.parameters(), first, online(), strict=True):
        torch.testing.assert_close(a, f + weight * (o - f))
    assert agent.policy_network is not agent.q_network
    plain = agent_for(compose_config(["optim.ema=null"]))  # the online network is the policy
    assert plain.averaged is None and plain.policy_network is plain.q_network


def test_an_ema_run_evaluates_saves_and_exports_the_average(tmp_path):
    from circle_agent import load_policy
    from circle_agent.run.trainer import Trainer
    from tests.conftest import TINY_RUN

    cfg = compose_config([*TINY_RUN, "logger=none", "collector=sync", "optim.ema=0.01"])
    trainer = Trainer(cfg, tmp_path, "ema")
    assert trainer.evaluations.q_network is trainer.agent.averaged.module
    trainer.run()
    policy, _ = load_policy(tmp_path)  # best.pt
    latest, _ = load_policy(tmp_path / "checkpoints" / "latest.pt")
    obs = TensorDict({"observation": torch.randn(64, 4)}, batch_size=[64])
    values = latest(obs.clone())["action_value"]
    torch.testing.assert_close(values, trainer.agent.policy_network(obs.clone())["action_value"])
    assert not torch.allclose(values, trainer.agent.q_network(obs.clone())["action_value"])
    assert policy(obs.clone())["action"].shape == (64,)


def test_a_dueling_network_adds_the_value_to_the_centred_advantages():
    q_network = q_network_for(compose_config(["network.dueling=true"]))
    dueling = q_network.module[0].module
    observation = torch.randn(5, 4)
    features = dueling.trunk(observation)
    value, advantage = dueling.value(features), dueling.advantage(features)
    q = dueling(observation)
    assert q.shape == (5, 21)
    torch.testing.assert_close(q.mean(-1, keepdim=True), value)
    # The greedy action is the advantage's argmax; Q minus V is the centred advantage.
    torch.testing.assert_close(q - value, advantage - advantage.mean(-1, keepdim=True))


@pytest.mark.parametrize(
    "network",
    [["network.dueling=true", "network.layer_norm=null"],
     ["network.dueling=true", "network.layer_norm=true"]],
)
def test_a_dueling_network_learns_through_torchrls_dqn_loss(network):
    agent = agent_for(compose_config([*network, "optim.lr=0.01"]))
    assert type(agent.loss).__name__ == "DQNLoss" and agent.fused is None
    layer_norms = [m for m in agent.q_network.modules() if isinstance(m, torch.nn.LayerNorm)]
    assert len(layer_norms) == (2 if "network.layer_norm=true" in network else 0)
    batch = random_batch(128, 4, 21)
    first = agent.update(batch)
    for _ in range(50):
        last = agent.update(batch)
    assert last < first
