"""``FusedUpdate`` (the default, ``loss.fast=true``) takes the steps torchrl's ``DQNLoss``,
autograd, ``clip_grad_norm_``, ``Adam`` and the target updaters take (``loss.fast=false``),
to float rounding, and keeps torchrl's and torch's tensors in step with its buffers."""

from __future__ import annotations

import io

import pytest
import torch
from tensordict import TensorDict
from torchrl.objectives import ValueEstimators

from circle_agent.dqn.fused_update import FusedUpdate, unsupported
from circle_agent.dqn.network import q_value_net
from tests.conftest import agent_for, compose_config

from .test_agent import random_batch
from .test_loss import agent_pair

CONFIGS = [
    [],
    ["loss=dqn"],
    ["loss.loss_function=smooth_l1"],
    ["loss.loss_function=l1"],
    ["loss.target_update=hard", "loss.hard_update_interval=2"],
    ["network.activation=tanh", "optim.weight_decay=0.01"],
    ["network.activation=elu", "optim.max_grad_norm=null"],
    ["network.num_cells=[32]", "experiment=report"],
    ["network.layer_norm=true"],
    ["network.layer_norm=true", "loss=dqn", "network.activation=tanh"],
]


def agents(overrides: list[str]):
    """The same initial agent twice: torchrl's step (reference) and the fused one."""
    reference, fused = agent_pair(overrides)
    assert reference.fused is None and isinstance(fused.fused, FusedUpdate)
    return reference, fused


def batch_for(agent, seed: int, size: int = 256) -> TensorDict:
    obs_dim = q_value_net(agent.q_network)[0].in_features
    batch = random_batch(size, obs_dim, 21, seed=seed)
    gen = torch.Generator().manual_seed(seed + 100)
    batch["next", "terminated"] = torch.rand(size, 1, generator=gen) < 0.1
    batch["steps_to_next_obs"] = torch.randint(1, 6, (size,), generator=gen)
    return batch


def step_both(pair, batches) -> list[torch.Tensor]:
    return [agent.update(batch) for agent, batch in zip(pair, batches, strict=True)]


def assert_same_state(reference, fused) -> None:
    for name in ("value_network_params", "target_value_network_params"):
        expected = getattr(reference.loss, name)
        for key, value in getattr(fused.loss, name).items(True, True):
            torch.testing.assert_close(value, expected[key], msg=f"{name} {key}")
    ref_state = reference.optimizer.state_dict()["state"]
    fused_state = fused.optimizer.state_dict()["state"]
    assert ref_state.keys() == fused_state.keys()
    for index, state in ref_state.items():
        for name in ("step", "exp_avg", "exp_avg_sq"):
            torch.testing.assert_close(fused_state[index][name], state[name])


@pytest.mark.parametrize("overrides", CONFIGS, ids=lambda o: " ".join(o) or "default")
def test_fused_steps_follow_torchrl(overrides):
    reference, fused = agents(overrides)
    for seed in range(12):
        batches = [batch_for(reference, seed), batch_for(reference, seed)]
        losses = step_both((reference, fused), batches)
        torch.testing.assert_close(losses[1], losses[0])
        torch.testing.assert_close(batches[1]["td_error"], batches[0]["td_error"])
    assert losses[0] > 0
    assert_same_state(reference, fused)
    first = fused.loss.value_network_params["module", "0", "module", "0", "weight"]
    initial = agents(overrides)[1].loss.value_network_params["module", "0", "module", "0", "weight"]
    assert not torch.allclose(first, initial)  # the steps moved the network


def test_prioritized_weights_weigh_the_fused_loss_as_in_dqn_loss():
    reference, fused = agents(["replay_buffer=prioritized"])
    for seed in range(4):
        batches = [batch_for(reference, seed) for _ in range(2)]
        for batch in batches:
            batch["priority_weight"] = torch.linspace(0.1, 1.0, 256)
        losses = step_both((reference, fused), batches)
        torch.testing.assert_close(losses[1], losses[0])
    assert_same_state(reference, fused)


def test_steps_at_once_are_the_steps_one_by_one():
    _, at_once = agents([])
    _, one_by_one = agents([])
    batches = [batch_for(at_once, seed) for seed in range(4)]
    samples = torch.cat(batches)
    losses = at_once.fused.steps(samples, 4)
    singles = torch.stack([one_by_one.update(batch) for batch in batches])
    torch.testing.assert_close(losses, singles)
    torch.testing.assert_close(samples["td_error"], torch.cat([b["td_error"] for b in batches]))
    assert_same_state(one_by_one, at_once)


@pytest.mark.skipif(not torch.backends.mkldnn.is_available(), reason="torch without oneDNN")
def test_the_products_over_many_values_go_through_onednn_to_the_same_steps():
    _, through_onednn = agents([])
    _, through_mkl = agents([])
    layers = through_onednn.fused._layers  # 4 -> 100 -> 100 -> 21
    assert [layer.onednn_forward for layer in layers] == [False, True, True]
    assert [layer.onednn_backward for layer in layers] == [True, True, False]
    for layer in through_mkl.fused._layers:
        layer.onednn_forward = layer.onednn_backward = False
    for seed in range(6):
        batches = [batch_for(through_mkl, seed) for _ in range(2)]
        losses = step_both((through_mkl, through_onednn), batches)
        torch.testing.assert_close(losses[1], losses[0])
        torch.testing.assert_close(batches[1]["td_error"], batches[0]["td_error"])
    assert_same_state(through_mkl, through_onednn)


def test_the_network_and_adam_state_are_views_of_the_flat_buffers():
    _, agent = agents([])
    agent.update(batch_for(agent, 0))
    fused = agent.fused
    network = agent.q_network
    for param in network.parameters():
        assert param.untyped_storage().data_ptr() == fused._flat.untyped_storage().data_ptr()
    with torch.no_grad():  # a change through the network is the buffer's
        next(network.parameters()).add_(1.0)
    assert fused._flat[0] == next(network.parameters()).view(-1)[0]


def test_a_loaded_checkpoint_is_bound_again_and_goes_on_as_the_original():
    """torch's ``Optimizer.load_state_dict`` gives new state tensors; the next step binds
    them, so a resumed agent takes the same steps as one that never stopped."""
    _, original = agents([])
    for seed in range(3):
        original.update(batch_for(original, seed))
    saved = io.BytesIO()
    torch.save({"loss": original.loss.state_dict(), "optim": original.optimizer.state_dict()},
               saved)
    saved.seek(0)
    _, resumed = agents(["seed=7"])
    state = torch.load(saved, weights_only=False)
    resumed.loss.load_state_dict(state["loss"])
    resumed.optimizer.load_state_dict(state["optim"])
    assert not resumed.fused._bound()
    for seed in range(3, 6):
        losses = [agent.update(batch_for(agent, seed)) for agent in (original, resumed)]
        torch.testing.assert_close(losses[1], losses[0])
    assert resumed.fused._bound()
    assert_same_state(original, resumed)


def assert_reported_and_not_applied(agent, batch, what: str) -> None:
    """``agent.update(batch)`` calls ``on_non_finite(what)`` and leaves the network as it was."""
    before = [p.detach().clone() for p in agent.q_network.parameters()]
    reported = []

    def stop(message):
        reported.append(message)
        raise RuntimeError(message)

    with pytest.raises(RuntimeError):
        agent.update(batch, on_non_finite=stop)
    assert reported == [what]
    for old, new in zip(before, agent.q_network.parameters(), strict=True):
        assert torch.equal(old, new)


def test_a_non_finite_step_is_reported_and_not_applied():
    _, agent = agents([])
    agent.update(batch_for(agent, 0))
    batch = batch_for(agent, 1)
    batch["next", "reward"][3] = float("nan")
    assert_reported_and_not_applied(agent, batch, "the loss")


def test_what_the_fused_step_does_not_take_is_left_to_torchrl():
    assert agent_for(compose_config(["loss.fast=false"])).fused is None
    assert agent_for(compose_config(["optim.compile=true"])).fused is None
    agent = agent_for(compose_config([]))
    agent.loss.make_value_estimator(ValueEstimators.TDLambda, gamma=0.9, lmbda=0.9)
    assert unsupported(agent.loss, agent.optimizer, agent.target_updater) == (
        "the value estimator is not TD(0)"
    )
    agent = agent_for(compose_config([]))
    sgd = torch.optim.SGD(agent.loss.parameters(), lr=0.1)
    assert "not Adam" in unsupported(agent.loss, sgd, agent.target_updater)


def test_the_fused_step_reads_linear_layernorm_activation_groups_and_nothing_else():
    from torch import nn

    from circle_agent.dqn.fused_update import _groups

    linear = nn.Linear(4, 4)
    assert _groups(nn.Sequential(linear, nn.LayerNorm(4), nn.ReLU(), nn.Linear(4, 2))) == [
        (0, 1, "relu"), (3, None, None)]
    assert _groups(nn.Sequential(linear, nn.Tanh(), nn.Linear(4, 2))) == [
        (0, None, "tanh"), (2, None, None)]
    assert "is not ReLU, Tanh or ELU" in _groups(nn.Sequential(linear, nn.Linear(4, 2)))
    assert "not Linear" in _groups(nn.Sequential(linear, nn.ReLU()))
    assert "not Linear" in _groups(nn.Sequential(linear, nn.LayerNorm(4)))
    assert "without weight and bias" in _groups(
        nn.Sequential(linear, nn.LayerNorm(4, elementwise_affine=False), nn.ReLU(),
                      nn.Linear(4, 2)))


@pytest.mark.parametrize("loss_function", ["smooth_l1", "l1"])
def test_an_infinite_loss_with_a_clamped_slope_is_still_reported(loss_function):
    """smooth_l1 and l1 clamp the slope: an infinite TD error leaves the gradient finite,
    and the loss is what tells."""
    _, agent = agents([f"loss.loss_function={loss_function}"])
    batch = batch_for(agent, 0)
    batch["next", "reward"][3] = float("inf")
    assert_reported_and_not_applied(agent, batch, "the loss")


def test_a_state_dict_handed_to_torchs_adam_keeps_one_step_per_parameter():
    """The fused step shares one ``step`` tensor; its state dict gives each parameter
    its own, so torch's Adam given it counts steps as usual, and the original is untouched."""
    reference, fused = agents([])
    for seed in range(3):
        fused.update(batch_for(fused, seed))
    reference.optimizer.load_state_dict(fused.optimizer.state_dict())
    reference.update(batch_for(reference, 3))
    steps = [s["step"].item() for s in reference.optimizer.state_dict()["state"].values()]
    assert steps == [4.0] * len(steps)
    assert fused.fused._step.item() == 3.0
