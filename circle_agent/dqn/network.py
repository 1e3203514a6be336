"""The Q network: a torchrl ``MLP`` inside a ``QValueActor``, and the one way into it.

``network`` config group: :data:`NETWORKS`. The network is built from the
task's specs alone (observation size, number of actions), so a checkpoint
can be turned back into a policy without starting MuJoCo.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum
from typing import TYPE_CHECKING

import torch
from omegaconf import DictConfig
from torch import nn

from circle_agent.common.options import ConfigError, Option, OptionGroup, require

if TYPE_CHECKING:  # torchrl is imported when a network is built: the config loads without it
    from torchrl.data import Categorical
    from torchrl.modules import QValueActor

    from circle_agent.tasks.base import Task

POLICY_OBSERVATION_KEY = "observation"
"""What the Q network reads (every task's env writes it)."""

ACTIVATIONS = {"relu": nn.ReLU, "tanh": nn.Tanh, "elu": nn.ELU}


class Activation(Enum):
    relu = "relu"
    tanh = "tanh"
    elu = "elu"


@dataclass
class NetworkConfig:
    """The Q network: an MLP from the observation to one value per action."""

    num_cells: list[int] = field(default_factory=lambda: [100, 100])
    activation: Activation = Activation.relu
    difference_gain: float | None = None
    """For stacked 2-D positions (``env.obs=xy_history``): the first layer starts by
    seeing the newest position and this factor times each step between consecutive
    positions (:func:`differences_map`), then trains as usual; null: ``nn.Linear``'s
    initialisation. 100 is ``position_scale / (linear_speed * control_timestep)`` of
    the default task (3 / 0.03): a step of the robot then reads as its heading."""
    dueling: bool | None = None
    """true: the hidden layers feed two heads, a state value ``V`` and the advantages
    ``A``, and ``Q = V + A - mean(A)`` (:class:`DuelingMLP`); null or false: one head."""
    layer_norm: bool | None = None
    """true: a LayerNorm after each hidden layer's linear map, before its activation."""


def _check_network(network: DictConfig) -> None:
    for index, width in enumerate(network.num_cells):
        require(width >= 1, f"network.num_cells[{index}]", ">= 1", width)
    if network.difference_gain is not None:
        require(network.difference_gain > 0, "network.difference_gain", "> 0 or null",
                network.difference_gain)


def differences_map(observation_size: int, gain: float) -> torch.Tensor:
    """``D`` with ``D @ [p_1, ..., p_k] = [p_k, gain (p_k - p_(k-1)), ..., gain (p_2 - p_1)]``
    for ``k`` stacked 2-D positions, oldest first (``env.obs=xy_history``)."""
    if observation_size % 2 or observation_size < 4:
        raise ConfigError(
            "network.difference_gain needs stacked (x, y) positions "
            f"(env.obs=xy_history with env.history >= 2); the observation has {observation_size}"
        )
    frames = observation_size // 2
    eye = torch.eye(2)
    rows = [torch.zeros(2, observation_size)]
    rows[0][:, -2:] = eye
    for newer in range(frames - 1, 0, -1):
        row = torch.zeros(2, observation_size)
        row[:, 2 * newer : 2 * newer + 2] = gain * eye
        row[:, 2 * newer - 2 : 2 * newer] = -gain * eye
        rows.append(row)
    return torch.cat(rows)


def action_spec(n_actions: int) -> Categorical:
    """The discrete action spec of one env (one index per action)."""
    from torchrl.data import Categorical

    return Categorical(n_actions, shape=(), dtype=torch.int64)


class DuelingMLP(nn.Module):
    """``Q(s, a) = V(s) + A(s, a) - mean_a A(s, a)`` (Wang et al., 2016, "Dueling Network
    Architectures"), both heads linear on one shared torchrl ``MLP`` trunk.

    torchrl ships the dueling head only with a convolutional trunk (``DuelingCnnDQNet``),
    so the head on an MLP trunk is written here."""

    def __init__(self, trunk: nn.Module, width: int, n_actions: int) -> None:
        super().__init__()
        self.trunk = trunk
        self.value = nn.Linear(width, 1)
        self.advantage = nn.Linear(width, n_actions)

    def forward(self, observation: torch.Tensor) -> torch.Tensor:
        features = self.trunk(observation)
        advantage = self.advantage(features)
        return self.value(features) + advantage - advantage.mean(-1, keepdim=True)


def make_q_network(
    network: DictConfig, observation_size: int, n_actions: int, position_frames: int | None = None
) -> QValueActor:
    """Greedy Q-value actor: MLP ``observation -> num_cells -> n_actions`` + argmax (with
    ``network.dueling``, the value and advantage heads of :class:`DuelingMLP`); with
    ``network.difference_gain`` the first layer starts as ``nn.Linear``'s random
    layer applied to :func:`differences_map` of the input (one matrix, trained as usual),
    which needs an observation of ``position_frames`` >= 2 stacked positions."""
    from torchrl.modules import MLP

    cells = list(network.num_cells)
    norm = {}
    if network.layer_norm:
        norm = dict(norm_class=nn.LayerNorm, norm_kwargs=[{"normalized_shape": w} for w in cells])
    activation = ACTIVATIONS[network.activation.name]
    if network.dueling:
        trunk = MLP(in_features=observation_size, out_features=cells[-1], num_cells=cells[:-1],
                    activation_class=activation, activate_last_layer=True, **norm)
        mlp: nn.Module = DuelingMLP(trunk, cells[-1], n_actions)
    else:
        mlp = MLP(in_features=observation_size, out_features=n_actions, num_cells=cells,
                  activation_class=activation, **norm)
    if network.difference_gain is not None:
        if (position_frames or 0) < 2:
            raise ConfigError(
                f"network.difference_gain={network.difference_gain}: must be null unless the "
                "observation is stacked positions (env.obs=xy_history, env.history >= 2)"
            )
        first = (mlp.trunk if network.dueling else mlp)[0]
        with torch.no_grad():  # nn.Linear's init on the differences, then trained as usual
            first.weight.copy_(first.weight @ differences_map(observation_size,
                                                              network.difference_gain))
    return q_value_actor(mlp, n_actions)


def q_value_actor(action_values: nn.Module, n_actions: int) -> QValueActor:
    """A greedy policy (TensorDict module) around any ``observation -> [n_actions]`` module:
    a Q network's MLP, or a hand-written controller scored like one (the task's oracle)."""
    from torchrl.data import Composite
    from torchrl.modules import QValueActor

    return QValueActor(
        module=action_values,
        in_keys=[POLICY_OBSERVATION_KEY],
        spec=Composite(action=action_spec(n_actions)),
    )


def oracle_actor(task: Task) -> QValueActor:
    """The task's oracle (``task.oracle()``, which raises where the task has none) as a
    greedy policy."""
    return q_value_actor(task.oracle(), task.n_actions)


NETWORKS = OptionGroup(
    "network", {"mlp": Option(NetworkConfig, make_q_network, _check_network)}, tag=None
)


def q_value_net(q_network: QValueActor | nn.Module) -> nn.Module:
    """The ``observation -> Q values`` module inside a ``QValueActor`` (plain tensors in
    and out); any other module is returned as it is.

    The one place that knows where torchrl keeps it (``module[0].module``).
    """
    from torchrl.modules import QValueActor

    if isinstance(q_network, QValueActor):
        return q_network.module[0].module
    return q_network


QNET_PREFIX = ("module", "0", "module")
"""Where a ``QValueActor``'s parameters hold :func:`q_value_net`'s parameters."""


def make_constant_q_network(q_network: QValueActor, action: int) -> QValueActor:
    """``q_network`` changed so that its greedy action is always ``action`` (tests, benchmarks)."""
    last = q_value_net(q_network)[-1]
    with torch.no_grad():
        last.weight.zero_()
        last.bias.zero_()
        last.bias[action] = 1.0
    return q_network
