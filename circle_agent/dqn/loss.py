"""torchrl's ``DQNLoss`` with its forward pass on plain tensors (``loss.fast=true``)."""

from __future__ import annotations

import torch
from tensordict import TensorDict, TensorDictBase
from torch import nn
from torch.nn import functional as F
from torchrl.modules import QValueActor
from torchrl.objectives import DQNLoss
from torchrl.objectives.utils import distance_loss
from torchrl.objectives.value import TD0Estimator
from torchrl.objectives.value.functional import td0_return_estimate

from circle_agent.dqn.network import QNET_PREFIX, q_value_net


class TensorDQNLoss(DQNLoss):
    """``DQNLoss`` computing the same loss, TD errors and gradients on plain tensors.

    ``DQNLoss.forward`` runs the Q network three times per double-DQN batch
    (online on the observation, online and target on the next one), each
    time through ``TensorDictModule``/``QValueModule`` and inside a
    parameter swap (``to_module``). For the project's small network that
    bookkeeping is a large share of the forward pass (BENCHMARKS.md). This
    forward calls the actor's inner network directly (its parameters are the
    loss's online parameters) and runs the same layers
    with the target parameters through ``torch.nn.functional.linear``
    (``torch.func.functional_call`` costs more than the math here); the TD(0)
    target is torchrl's ``td0_return_estimate``, the distance and reduction
    are ``DQNLoss``'s own. Everything else (parameters, target updaters,
    value estimator, state dict) is ``DQNLoss``'s, so ``SoftUpdate``,
    ``HardUpdate`` and checkpoints work unchanged. ``tests/dqn/test_loss.py``
    checks loss, TD errors and gradients against ``DQNLoss.forward``.

    Supported: a ``QValueActor`` over a categorical action whose network is a
    sequence of ``Linear`` and ``LayerNorm`` layers and parameter-free layers
    (torchrl's ``MLP``, ``network.layer_norm`` included), the TD(0) estimator
    without reward standardisation (with ``steps_to_next_obs`` for n-step
    transitions), DQN or double DQN.
    """

    def __init__(self, value_network: QValueActor, **kwargs):
        super().__init__(value_network, **kwargs)
        if self.action_space != "categorical":
            raise ValueError(f"TensorDQNLoss needs a categorical action, got {self.action_space}")
        self._qnet: nn.Sequential = q_value_net(value_network)
        reason = self.unsupported(self._qnet)
        if reason is not None:
            raise ValueError(f"TensorDQNLoss: {reason}")
        (self._observation_key,) = value_network.module[0].in_keys

    @property
    def qnet(self) -> nn.Sequential:
        """The Q network's ``observation -> Q values`` layers (the online parameters)."""
        return self._qnet

    @staticmethod
    def unsupported(qnet: nn.Module) -> str | None:
        """Why this loss cannot run the Q network ``qnet`` (``None``: it can)."""
        if not isinstance(qnet, nn.Sequential):
            return f"the Q network ({type(qnet).__name__}) is not an nn.Sequential"
        for index, layer in enumerate(qnet):
            has_params = any(True for _ in layer.parameters())
            if has_params and type(layer) not in (nn.Linear, nn.LayerNorm):
                return f"layer {index} ({layer}) is neither nn.Linear nor nn.LayerNorm"
        return None

    def _target_qnet(self, observation: torch.Tensor) -> torch.Tensor:
        """The Q network's layers applied with the target parameters."""
        params = self.target_value_network_params
        x = observation
        for index, layer in enumerate(self._qnet):
            kind = type(layer)
            if kind not in (nn.Linear, nn.LayerNorm):
                x = layer(x)
                continue
            weight = params.get((*QNET_PREFIX, str(index), "weight"), None)
            bias = params.get((*QNET_PREFIX, str(index), "bias"), None)
            if kind is nn.Linear:
                x = F.linear(x, weight, bias)
            else:
                x = F.layer_norm(x, layer.normalized_shape, weight, bias, layer.eps)
        return x

    def forward(self, tensordict: TensorDictBase) -> TensorDict:
        estimator = self.value_estimator
        if not isinstance(estimator, TD0Estimator) or estimator.average_rewards:
            raise ValueError("TensorDQNLoss supports the TD(0) value estimator only")
        keys = self.tensor_keys
        observation = tensordict.get(self._observation_key)
        next_observation = tensordict.get(("next", self._observation_key))
        action = tensordict.get(keys.action)
        if action.ndim == observation.ndim - 1:
            action = action.unsqueeze(-1)
        pred_val_index = self._qnet(observation).gather(-1, action).squeeze(-1)
        with torch.no_grad():
            next_target_q = self._target_qnet(next_observation)
            if self.double_dqn:
                next_action = self._qnet(next_observation).argmax(-1, keepdim=True)
                next_value = next_target_q.gather(-1, next_action)
            else:
                next_value = next_target_q.max(-1, keepdim=True).values
            reward = tensordict.get(("next", keys.reward))
            terminated = tensordict.get(
                ("next", keys.terminated), default=tensordict.get(("next", keys.done))
            )
            gamma = estimator.gamma
            steps = tensordict.get(estimator.tensor_keys.steps_to_next_obs, None)
            if steps is not None:  # n-step transitions, as TD0Estimator reads them
                gamma = gamma ** steps.view_as(reward)
            target_value = td0_return_estimate(gamma, next_value, reward, terminated).squeeze(-1)
            priority = (pred_val_index - target_value).pow(2).unsqueeze(-1)
        tensordict.set(keys.priority, priority, inplace=True)
        loss = distance_loss(pred_val_index, target_value, self.loss_function)
        weights = None
        if self.use_prioritized_weights in (True, "auto"):
            weights = tensordict.get(keys.priority_weight, default=None)
        return TensorDict(loss=self._reduce_loss(loss, tensordict=tensordict, weights=weights))
