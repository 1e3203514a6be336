"""The collector's epsilon-greedy DQN policy in one module.

``TensorDictSequential(QValueActor, EGreedyModule)`` runs three TensorDict
modules per environment step; their key lookups, spec checks and
``TensorDict`` writes cost several times what the MLP itself does
(BENCHMARKS.md), and the collector calls the policy once per step.
:class:`EGreedyQPolicy` does the same arithmetic on plain tensors: the same
keys and values, and the same draws from torch's generator in the same order,
so a run's actions are those of the torchrl composition
(``tests/dqn/test_egreedy_policy.py``).
"""

from __future__ import annotations

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase
from torchrl.data import Composite
from torchrl.envs.utils import ExplorationType, exploration_type
from torchrl.modules import EGreedyModule, QValueActor

from circle_agent.dqn.network import q_value_net


class EGreedyQPolicy(TensorDictModuleBase):
    """``observation -> action, action_value, chosen_action_value`` as
    ``QValueActor`` then ``EGreedyModule`` write them (categorical actions).

    The modules are held, not copied: the Q network's weights and the
    exploration's epsilon are the learner's.
    """

    def __init__(self, q_network: QValueActor, exploration: EGreedyModule) -> None:
        super().__init__()
        action_space = q_network.module[-1].action_space
        if action_space != "categorical":
            raise ValueError(f"EGreedyQPolicy: categorical actions only (got {action_space!r})")
        self.q_network, self.exploration = q_network, exploration
        self.in_keys = list(q_network.in_keys)
        self.out_keys = ["action", "action_value", "chosen_action_value"]
        self._random_actions = {}  # batch shape -> the action spec expanded to it

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        action_value = q_value_net(self.q_network)(tensordict.get(self.in_keys[0]))
        action = torch.argmax(action_value, dim=-1)
        chosen_action_value = action_value.gather(-1, action.unsqueeze(-1))
        if exploration_type() in (ExplorationType.RANDOM, None):
            explore = torch.rand(tensordict.shape) < self.exploration.eps
            action = torch.where(explore, self._random_spec(action.shape).rand(), action)
        tensordict.set("action", action)
        tensordict.set("action_value", action_value)
        tensordict.set("chosen_action_value", chosen_action_value)
        return tensordict

    def _random_spec(self, shape: torch.Size):
        spec = self._random_actions.get(shape)
        if spec is None:
            spec = self.exploration.spec
            if isinstance(spec, Composite):
                spec = spec[self.exploration.action_key]
            spec = self._random_actions[shape] = spec.expand(shape)
        return spec


def make_exploration_policy(
    q_network: QValueActor, exploration: TensorDictModuleBase
) -> TensorDictModuleBase:
    """Greedy actor followed by the exploration module: the collector's policy.

    Epsilon-greedy over frames gets :class:`EGreedyQPolicy`, the same composition in one
    module; any other exploration module follows the actor in a ``TensorDictSequential``.
    """
    from tensordict.nn import TensorDictSequential

    if isinstance(exploration, EGreedyModule) and type(q_network) is QValueActor:
        return EGreedyQPolicy(q_network, exploration)
    return TensorDictSequential(q_network, exploration)
