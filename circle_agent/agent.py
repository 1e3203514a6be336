"""The DQN agent from torchrl parts: Q network, loss, target updater, optimiser.

Factories in the style of TorchRL's ``sota-implementations/dqn/utils_*.py``:
each takes its config group and the environment's specs, and returns a
torchrl/torch object; the training loop only wires them together.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import torch
from omegaconf import DictConfig
from tensordict import TensorDictBase
from torch import nn
from torchrl.data import Categorical, Composite
from torchrl.modules import MLP, QValueActor
from torchrl.objectives import DQNLoss, HardUpdate, SoftUpdate
from torchrl.objectives.utils import TargetNetUpdater

from circle_agent.dqn_loss import TensorDQNLoss
from circle_agent.envs.factory import num_actions, observation_size
from circle_agent.envs.transforms import POLICY_OBSERVATION_KEY
from circle_agent.soft_update import ForeachSoftUpdate

ACTIVATIONS = {"relu": nn.ReLU, "tanh": nn.Tanh, "elu": nn.ELU}


def action_spec(env_cfg: DictConfig) -> Categorical:
    """The discrete action spec of one env (one index per omega, or per maze move)."""
    return Categorical(num_actions(env_cfg), shape=(), dtype=torch.int64)


def make_q_network(cfg: DictConfig) -> QValueActor:
    """Greedy Q-value actor: MLP ``observation -> num_cells -> n_actions`` + argmax.

    Built from the config alone (no environment), so a checkpoint can be
    turned back into a policy without starting MuJoCo.
    """
    mlp = MLP(
        in_features=observation_size(cfg.env),
        out_features=num_actions(cfg.env),
        num_cells=list(cfg.network.num_cells),
        activation_class=ACTIVATIONS[cfg.network.activation.name],
    )
    return QValueActor(
        module=mlp,
        in_keys=[POLICY_OBSERVATION_KEY],
        spec=Composite(action=action_spec(cfg.env)),
    )


def make_constant_q_network(cfg: DictConfig, action: int) -> QValueActor:
    """A Q network whose greedy action is always ``action`` (for tests and benchmarks)."""
    network = make_q_network(cfg)
    last = network.module[0].module[-1]
    with torch.no_grad():
        last.weight.zero_()
        last.bias.zero_()
        last.bias[action] = 1.0
    return network


def make_loss(cfg: DictConfig, q_network: QValueActor) -> DQNLoss:
    """torchrl ``DQNLoss`` (optionally double DQN) with a TD(0) value estimator.

    ``loss.fast`` (default) gives ``TensorDQNLoss``, the same loss computed on
    plain tensors.
    """
    loss_class = TensorDQNLoss if cfg.loss.fast else DQNLoss
    loss = loss_class(
        value_network=q_network,
        loss_function=cfg.loss.loss_function.name,
        delay_value=True,
        double_dqn=cfg.loss.double_dqn,
        # A categorical spec: with the default one-hot handling the loss would
        # silently compute (q * action).sum(-1) on an index.
        action_space=action_spec(cfg.env),
    )
    loss.make_value_estimator(gamma=cfg.loss.gamma)
    return loss


def make_target_updater(cfg: DictConfig, loss: DQNLoss) -> TargetNetUpdater:
    """``SoftUpdate`` (Polyak, ``tau`` per update) or ``HardUpdate`` (copy every N updates).

    With ``loss.fast`` the soft update is ``ForeachSoftUpdate`` (same arithmetic, one fused op).

    torchrl's ``HardUpdate`` copies when its counter reaches the interval and
    then restarts from 0, i.e. every ``interval + 1`` steps; it is given
    ``N - 1`` so that the copy happens every ``loss.hard_update_interval`` updates.
    """
    if cfg.loss.target_update.name == "soft":
        soft_update = ForeachSoftUpdate if cfg.loss.fast else SoftUpdate
        return soft_update(loss, tau=cfg.loss.tau)
    return HardUpdate(loss, value_network_update_interval=cfg.loss.hard_update_interval - 1)


def make_optimizer(cfg: DictConfig, loss: DQNLoss) -> torch.optim.Adam:
    """Adam over the loss's trainable parameters (the online Q network).

    ``fused=True``: one kernel for all parameters, 0.05 ms per step here
    against 0.22 ms for the default per-tensor loop (batch 256, 100-100 MLP).
    """
    return torch.optim.Adam(
        loss.parameters(), lr=cfg.optim.lr, weight_decay=cfg.optim.weight_decay, fused=True
    )


@dataclass
class Agent:
    """Everything the update step needs, built together from one config."""

    q_network: QValueActor
    loss: DQNLoss
    target_updater: TargetNetUpdater
    optimizer: torch.optim.Optimizer
    max_grad_norm: float | None = None
    loss_fn: Callable[[TensorDictBase], torch.Tensor] | None = None
    """The scalar loss of a batch; default: ``loss(batch)["loss"]``, eager."""

    def update(
        self, batch: TensorDictBase, on_non_finite: Callable[[str], None] | None = None
    ) -> torch.Tensor:
        """One gradient step on a sampled ``batch``; returns the (detached) loss.

        The loss writes each sample's TD error into ``batch["td_error"]``, which
        a prioritized buffer reads back as the new priorities. A NaN or
        infinite loss or gradient is never applied: ``on_non_finite(what)``
        is called instead (it is expected to raise).
        """
        loss = self.loss_fn(batch) if self.loss_fn else self.loss(batch)["loss"]
        if on_non_finite is not None and not torch.isfinite(loss):
            on_non_finite("the loss")
        self.optimizer.zero_grad(set_to_none=True)
        loss.backward()
        norm = nn.utils.clip_grad_norm_(self.loss.parameters(), self.max_grad_norm or float("inf"))
        if on_non_finite is not None and not torch.isfinite(norm):
            self.optimizer.zero_grad(set_to_none=True)
            on_non_finite("a gradient")
        self.optimizer.step()
        self.target_updater.step()
        return loss.detach()


def compiled_loss(loss: DQNLoss) -> Callable[[TensorDictBase], torch.Tensor]:
    """``loss(batch)["loss"]`` through ``torch.compile`` (inductor, static shapes).

    Dynamo traces the tensordict bookkeeping of ``DQNLoss`` away, and
    AOTAutograd compiles the backward too: here fwd+bwd fell from 2.05 to
    1.0 ms (batch 256). The first call compiles (about 20 s on this CPU,
    about 5 s when inductor's on-disk cache already holds the graphs).
    """

    def scalar_loss(batch: TensorDictBase) -> torch.Tensor:
        return loss(batch)["loss"]

    return torch.compile(scalar_loss, dynamic=False)


def make_agent(cfg: DictConfig) -> Agent:
    q_network = make_q_network(cfg)
    loss = make_loss(cfg, q_network)
    return Agent(
        q_network=q_network,
        loss=loss,
        target_updater=make_target_updater(cfg, loss),
        optimizer=make_optimizer(cfg, loss),
        max_grad_norm=cfg.optim.max_grad_norm,
        loss_fn=compiled_loss(loss) if cfg.optim.compile else None,
    )
