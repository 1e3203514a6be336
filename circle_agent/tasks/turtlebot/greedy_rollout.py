"""Greedy evaluation rollouts of the TurtleBot, stepped on the MuJoCo physics directly.

A greedy evaluation is one long sequential rollout of one robot. Through
TorchRL (``make_env(evaluation=True).rollout(policy)``) most of each step's
time goes to transforms and tensordict bookkeeping, not to the physics, and
the evaluations took a large share of a run's wall clock (BENCHMARKS.md).
:class:`GreedyRollout` drives one robot through the same step path as the
batched env (:class:`~.robots.Robots`), builds the observation with the same
:class:`~.observation.PolicyObservation` and calls the policy's action-value
function on a plain tensor, a network of ``Linear``, ``LayerNorm`` and
activation layers as the functional calls of its layers (:func:`layer_calls`).
``tests/tasks/test_greedy_rollout.py`` checks that it drives exactly the
trajectory of the TorchRL rollout.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import torch
from torch import nn
from torch.nn import functional as F
from torchrl.modules import MLP

from circle_agent.tasks.turtlebot.goals import GOAL_KEY
from circle_agent.tasks.turtlebot.observation import FrameHistory, PolicyObservation
from circle_agent.tasks.turtlebot.perturbations import Perturbation, PerturbedSteps
from circle_agent.tasks.turtlebot.robots import Robots


def _layer_call(layer: nn.Module) -> Callable[[torch.Tensor], torch.Tensor] | None:
    """The functional op that ``layer.forward`` calls, bound to its parameters (``None``:
    not one of these layers, or one with a hook)."""
    if layer._forward_hooks or layer._forward_pre_hooks:
        return None
    kind = type(layer)
    if kind is nn.Linear:
        return lambda x: F.linear(x, layer.weight, layer.bias)
    if kind is nn.LayerNorm:
        return lambda x: F.layer_norm(x, layer.normalized_shape, layer.weight, layer.bias,
                                      layer.eps)
    if kind is nn.ReLU and not layer.inplace:
        return F.relu
    if kind is nn.Tanh:
        return torch.tanh
    if kind is nn.ELU and not layer.inplace:
        return lambda x: F.elu(x, layer.alpha)
    return None


def layer_calls(
    action_values: Callable[[torch.Tensor], torch.Tensor],
) -> Callable[[torch.Tensor], torch.Tensor]:
    """``action_values``, an ``nn.Sequential`` (torchrl's ``MLP`` among them) of
    ``Linear``, ``LayerNorm``, ``ReLU``, ``Tanh`` and ``ELU`` layers, as the chain of the
    functional ops their ``forward`` methods call, on the same parameters: the same
    numbers without ``nn.Module``'s call machinery, about a tenth of a greedy rollout's time
    per step on one observation (BENCHMARKS.md). Anything else, or a module with hooks,
    is returned as it is."""
    if type(action_values) not in (nn.Sequential, MLP):
        return action_values
    if action_values._forward_hooks or action_values._forward_pre_hooks:
        return action_values
    if getattr(action_values, "_reshape_out", False):  # an MLP with shaped outputs
        return action_values
    calls = [_layer_call(layer) for layer in action_values]
    if not calls or any(call is None for call in calls):
        return action_values

    def forward(x: torch.Tensor) -> torch.Tensor:
        for call in calls:
            x = call(x)
        return x

    return forward


@dataclass(frozen=True)
class RolloutPath:
    """One greedy rollout: ``T`` actions, ``T + 1`` states."""

    positions: np.ndarray
    """``[T + 1, 2]`` robot positions, the start included (float64)."""
    headings: np.ndarray
    """``[T + 1, 2]`` (cos, sin) of the heading."""
    rewards: torch.Tensor
    """``[T]`` rewards of the configured variant (float32, as the TorchRL env gives)."""
    goals: np.ndarray
    """``[T + 1, 3]`` the commanded circle ``[radius, cx, cy]`` at each state (float32)."""
    left_arena: bool
    """Whether the rollout ended by leaving the workspace."""


class GreedyRollout:
    """Greedy rollouts of one robot from the evaluation start state.

    ``robot_kwargs`` are those of :class:`~.robots.Robots` for the evaluation
    episodes; ``omegas`` is the action grid. ``goal_switch`` ``(step, goal)``
    commands the circle ``goal`` ``[radius, cx, cy]`` from that step on.
    ``perturbation`` (:mod:`.perturbations`) changes what the policy senses, what the
    robot is commanded and the robot itself; its noise is drawn from ``seed``, the
    same draws in every rollout. The recorded path is the true one.
    """

    def __init__(
        self,
        robot_kwargs: dict,
        omegas: torch.Tensor,
        observation: PolicyObservation,
        goal_switch: tuple[int, np.ndarray] | None = None,
        perturbation: Perturbation | None = None,
        seed: int = 0,
    ) -> None:
        if perturbation is not None:
            robot_kwargs = perturbation.robot_kwargs(robot_kwargs)
        self._perturbation, self._seed = perturbation, seed
        self._robots = Robots(1, **robot_kwargs)
        self._omegas = omegas.numpy()
        self._observation = observation
        self._history = FrameHistory(observation.history, observation.finish)
        self._switch = goal_switch

    def _frame(self, observation: dict, perturbed: PerturbedSteps | None) -> torch.Tensor:
        # In NumPy, the same float32 numbers as in torch, for a third of the cost per step.
        state = {key: observation[key][0] for key in (*self._observation.signals, GOAL_KEY)}
        if perturbed is not None:
            sensed = perturbed.sensed(observation["position"][0], observation["heading"][0])
            state |= {"position": sensed[0], "heading": sensed[1]}
        return torch.from_numpy(self._observation(state))

    def __call__(
        self, action_values: Callable[[torch.Tensor], torch.Tensor], steps: int
    ) -> RolloutPath:
        """Drive ``steps`` greedy steps (fewer if the robot leaves the workspace);
        ``action_values`` maps an observation to one value per action."""
        robots = self._robots
        action_values = layer_calls(action_values)
        robots.reset()
        positions = np.empty((steps + 1, 2))
        headings = np.empty((steps + 1, 2))
        velocities = np.empty((steps, 3))
        goals = np.empty((steps + 1, 3), dtype=np.float32)
        observation = robots.observation()
        positions[0], headings[0] = observation["position"][0], observation["heading"][0]
        goals[0] = robots.goals[0]
        length, left_arena = steps, False
        perturbed = None if self._perturbation is None else self._perturbation.start(self._seed)
        with torch.inference_mode():
            seen = self._history.reset(self._frame(observation, perturbed))
            for t in range(steps):
                if self._switch is not None and t == self._switch[0]:
                    robots.goals[0] = self._switch[1]
                    seen = self._history.reset(self._frame(robots.observation(), perturbed))
                omega = self._omegas[int(action_values(seen).argmax())]
                robots.step(omega if perturbed is None else perturbed.commanded(omega))
                observation = robots.observation()
                seen = self._history.push(self._frame(observation, perturbed))
                positions[t + 1] = observation["position"][0]
                headings[t + 1] = observation["heading"][0]
                velocities[t] = observation["velocity"][0]
                goals[t + 1] = robots.goals[0]
                if robots.outside()[0]:
                    length, left_arena = t + 1, True
                    break
        # The step path's reward, of all the states at once.
        reached = slice(1, length + 1)
        rewards = robots.reward_of(positions[reached], velocities[:length], goals[reached])
        return RolloutPath(
            positions[: length + 1],
            headings[: length + 1],
            torch.from_numpy(rewards),
            goals[: length + 1],
            left_arena,
        )

    def close(self) -> None:
        """Nothing to release: the physics goes with the object."""
