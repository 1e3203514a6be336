"""``loss.fast=true`` (``TensorDQNLoss``, ``ForeachSoftUpdate``) computes what torchrl's
``DQNLoss`` and ``SoftUpdate`` compute."""

from __future__ import annotations

import pytest
import torch
from torchrl.objectives import DQNLoss, SoftUpdate

from circle_agent.dqn.loss import TensorDQNLoss
from circle_agent.dqn.soft_update import ForeachSoftUpdate
from tests.conftest import agent_for, compose_config

from .test_agent import random_batch


def agent_pair(overrides: list[str]):
    """The same initial agent twice: torchrl's loss and the tensor path."""
    agents = []
    for fast in ("false", "true"):
        torch.manual_seed(0)
        agents.append(agent_for(compose_config([*overrides, f"loss.fast={fast}"])))
    reference, fast = agents
    assert type(reference.loss) is DQNLoss and type(fast.loss) is TensorDQNLoss
    if "loss.target_update=hard" not in overrides:
        assert type(reference.target_updater) is SoftUpdate
        assert type(fast.target_updater) is ForeachSoftUpdate
    return reference, fast


def shift_targets(*agents) -> None:
    """Make the target networks differ from the online ones (identically in all agents)."""
    for agent in agents:
        gen = torch.Generator().manual_seed(1)
        with torch.no_grad():
            for p in agent.loss.target_value_network_params.values(True, True):
                p.add_(0.1 * torch.randn(p.shape, generator=gen))


@pytest.mark.parametrize(
    "overrides",
    [
        ["loss=double_dqn"],
        ["loss=dqn"],
        ["loss=double_dqn", "loss.loss_function=smooth_l1"],
        ["loss=dqn", "loss.gamma=0.5", "experiment=report"],
        ["loss=double_dqn", "network.layer_norm=true"],
    ],
)
def test_loss_td_errors_and_gradients_match_dqn_loss(overrides):
    reference, fast = agent_pair(overrides)
    shift_targets(reference, fast)
    obs_dim = fast.loss._qnet[0].in_features
    batches = []
    for agent in (reference, fast):
        batch = random_batch(256, obs_dim, 21, seed=3)
        batch["next", "terminated"] = batch["next", "done"].clone()  # some terminal steps
        loss = agent.loss(batch)["loss"]
        agent.optimizer.zero_grad(set_to_none=True)
        loss.backward()
        batches.append((loss.detach(), batch["td_error"]))
    torch.testing.assert_close(batches[1][0], batches[0][0])
    torch.testing.assert_close(batches[1][1], batches[0][1])
    assert batches[0][0] > 0
    ref_params = reference.loss.value_network_params
    for key, param in fast.loss.value_network_params.items(True, True):
        assert param.grad is not None and param.grad.abs().sum() > 0
        torch.testing.assert_close(param.grad, ref_params[key].grad)


def test_prioritized_weights_scale_the_loss_as_in_dqn_loss():
    reference, fast = agent_pair(["replay_buffer=prioritized"])
    losses = []
    for agent in (reference, fast):
        batch = random_batch(128, 4, 21, seed=5)
        batch["priority_weight"] = torch.linspace(0.1, 1.0, 128)
        losses.append(agent.loss(batch)["loss"].detach())
        unweighted = agent.loss(batch.exclude("priority_weight"))["loss"].detach()
        assert not torch.allclose(losses[-1], unweighted)
    torch.testing.assert_close(losses[1], losses[0])


@pytest.mark.parametrize("network", [[], ["network.layer_norm=true"]])
@pytest.mark.parametrize("target", ["soft", "hard"])
def test_training_steps_follow_dqn_loss(target, network):
    """Updates, Adam and target updates on both paths give the same networks."""
    overrides = [f"loss.target_update={target}", "loss.hard_update_interval=2", *network]
    reference, fast = agent_pair(overrides)
    for seed in range(5):
        losses = [agent.update(random_batch(256, 4, 21, seed=seed)) for agent in (reference, fast)]
        torch.testing.assert_close(losses[1], losses[0])
    for name in ("value_network_params", "target_value_network_params"):
        ref_params = getattr(reference.loss, name)
        for key, value in getattr(fast.loss, name).items(True, True):
            torch.testing.assert_close(value, ref_params[key])
    first = fast.loss.value_network_params["module", "0", "module", "0", "weight"]
    target_first = fast.loss.target_value_network_params["module", "0", "module", "0", "weight"]
    assert not torch.equal(first, target_first)  # the target lags behind


def test_n_step_bootstraps_are_discounted_as_in_dqn_loss():
    """``steps_to_next_obs`` (n-step transitions) discounts the bootstrap by gamma ** k
    on both paths, and changes the loss."""
    reference, fast = agent_pair(["loss.n_steps=3"])
    shift_targets(reference, fast)
    losses = []
    for agent in (reference, fast):
        batch = random_batch(256, 4, 21, seed=7)
        one_step = agent.loss(batch.clone())["loss"].detach()
        batch["steps_to_next_obs"] = torch.randint(1, 4, (256,), generator=torch.Generator())
        losses.append((agent.loss(batch)["loss"].detach(), batch["td_error"]))
        assert not torch.allclose(losses[-1][0], one_step)
    torch.testing.assert_close(losses[1][0], losses[0][0])
    torch.testing.assert_close(losses[1][1], losses[0][1])
