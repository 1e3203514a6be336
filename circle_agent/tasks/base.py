"""The task seam: what every task gives the rest of the project.

A task is built once from the config (``registry.make_task``) and knows its
own facts: the observation size, the number of discrete actions and what
each action means (``action_values``, e.g. the omega grid). It makes its
training and evaluation envs, owns its observation function, turns a greedy
rollout into an :class:`~.evaluation.Evaluation` (its success metric) and
draws its figures. Code outside ``tasks/`` asks the task, never which task it is.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, ClassVar

import torch
from omegaconf import MISSING, DictConfig

from circle_agent.common.options import require
from circle_agent.tasks.evaluation import Evaluation, greedy_rollout

if TYPE_CHECKING:
    from tensordict import TensorDictBase
    from tensordict.nn import TensorDictModuleBase
    from torchrl.envs import EnvBase


@dataclass
class EnvConfig:
    """Base of the ``env`` group; ``name`` picks the task (``registry.TASKS``)."""

    name: str = MISSING


@dataclass(frozen=True)
class GoalFunctions:
    """What a goal-conditioned task tells a hindsight replay buffer, on plain tensors.

    ``achieved_goal(position, motion, goal)``: the goal that a step reaching
    ``position`` with ``motion`` achieved in an episode commanded ``goal``, and
    whether it is one to relabel with (``[...]`` bool); ``reward(next_position,
    next_motion, goal)``: the step's reward, the env's own; ``observe(state)``: the
    policy's observation of a state (``position``, ``heading``, ``goal``); ``goal_key``
    and ``motion_key``: where the collected data keep the goal and the motion the
    reward reads; ``sensed_perturbed``: see below.
    """

    achieved_goal: Callable[
        [torch.Tensor, torch.Tensor, torch.Tensor], tuple[torch.Tensor, torch.Tensor]
    ]
    reward: Callable[[torch.Tensor, torch.Tensor, torch.Tensor], torch.Tensor]
    observe: Callable[[Mapping[str, torch.Tensor]], torch.Tensor]
    goal_key: str
    motion_key: str
    sensed_perturbed: bool = False
    """Whether the collected positions are perturbed ones (domain randomisation of what the
    policy senses), which a relabelling would read as the robot's."""


OUTSIDE_PREFIX = "outside_"
"""Names of held-out goals outside the range training draws from start with it
(extrapolation; the others are interpolation)."""


def inside_training_range(goal: str) -> bool:
    """Whether the held-out goal named ``goal`` lies inside the training range."""
    return not goal.startswith(OUTSIDE_PREFIX)

ActionValues = Callable[[torch.Tensor], torch.Tensor]
"""A policy's action-value function on plain tensors: observation ``[size]`` -> ``[n_actions]``."""


class Task(ABC):
    """One task: its specs, envs, evaluations and figures."""

    name: ClassVar[str]
    renders_video: ClassVar[bool] = False
    """Whether ``eval.video=true`` can draw this task (:meth:`save_video`)."""

    observation_size: int
    n_actions: int
    action_values: torch.Tensor | None = None
    """The value each discrete action stands for (float64), if any (omega, rad/s)."""
    position_frames: int | None = None
    """How many 2-D positions, oldest first, make the whole observation, where that is
    all it is (``network.difference_gain`` needs two or more); ``None`` otherwise."""

    def __init__(self, env_cfg: DictConfig, eval_cfg: DictConfig) -> None:
        self.env_cfg, self.eval_cfg = env_cfg, eval_cfg

    @property
    def num_envs(self) -> int:
        """Environments stepping at once in a training env (robots, walkers)."""
        return self.env_cfg.num_robots

    @abstractmethod
    def make_env(
        self, *, evaluation: bool = False, max_steps: int | None = None, seed: int | None = None
    ) -> EnvBase:
        """The training env (``num_envs`` at once), or with ``evaluation`` the evaluation
        env: one episode from the start state, ``eval.steps`` long."""

    @abstractmethod
    def evaluation_of(self, rollout: TensorDictBase) -> Evaluation:
        """The evaluation of one greedy TorchRL rollout ``[T]`` of the evaluation env."""

    def make_evaluator(self) -> Evaluator:
        """What runs the greedy evaluations of this task."""
        return Evaluator(self)

    @abstractmethod
    def evaluation_figure(
        self, evaluation: Evaluation, path: Path, policy: TensorDictModuleBase, title: str
    ) -> Path:
        """The picture of an evaluation (the driven path, a Q table, ...)."""

    def export_contract(self) -> dict:
        """What a controller outside this package needs to drive an exported policy (JSON
        data): how to make the observation, what each action index commands, how often."""
        raise NotImplementedError(f"the {self.name} task has no export contract")

    def make_gym_env(self):
        """One training env of this task behind Gymnasium's API (discrete actions), for
        libraries that train through it (``bench/peer_sb3.py``)."""
        raise NotImplementedError(f"the {self.name} task has no Gymnasium face")

    def save_video(self, evaluation: Evaluation, path: Path) -> Path:
        """A video of the evaluation's rollout at ``path`` (tasks with ``renders_video``)."""
        raise NotImplementedError(f"the {self.name} task renders no video")

    def oracle(self) -> torch.nn.Module:
        """A hand-written controller scored like a Q network (observation ->
        ``[n_actions]``), the reference a learned policy is measured against."""
        raise ValueError(f"policy=oracle: env={self.name} has no oracle controller")

    def policy_map_input(self, positions: torch.Tensor) -> tuple[torch.Tensor, str] | None:
        """Policy observations at planar ``positions`` ``[N, 2]`` and a note on what
        else they assume, or ``None`` for a task without a plane to map."""
        return None

    def goal_functions(self) -> GoalFunctions | None:
        """A goal-conditioned task's functions for hindsight relabelling, else ``None``."""
        return None

    def held_out_evaluators(self) -> dict[str, Evaluator]:
        """Evaluators of goals held out of training, by name (those outside the training
        range prefixed ``OUTSIDE_PREFIX``), run once at the end of a run; none for a task
        without goals."""
        return {}

    def perturbations(self) -> dict[str, list[tuple[str, Any]]]:
        """Named perturbations of the evaluation, each as ``(strength, perturbation)``
        pairs (the robustness table); none for a task without them."""
        return {}

    def perturbed_evaluator(self, perturbation: Any) -> Evaluator:
        """The evaluator of the greedy rollout under one of :meth:`perturbations`."""
        raise NotImplementedError(f"{type(self).__name__} has no perturbations")

    def held_out_figure(self, evaluations: dict[str, Evaluation], path: Path) -> Path | None:
        """The picture of the held-out evaluations together, or ``None`` (no such picture)."""
        return None

    def reward_profile(self) -> tuple[torch.Tensor, torch.Tensor, str] | None:
        """(distance, reward, title) of the reward against the distance from the
        origin, or ``None`` where the task has no such profile."""
        return None


class Evaluator:
    """Greedy evaluations through the task's TorchRL evaluation env."""

    def __init__(self, task: Task) -> None:
        self.task = task
        self._env = task.make_env(evaluation=True)

    def __call__(self, policy: TensorDictModuleBase, action_values: ActionValues) -> Evaluation:
        """Evaluate ``policy`` (``action_values``: the same policy on plain tensors)."""
        return self.task.evaluation_of(greedy_rollout(policy, self._env, self.task.eval_cfg.steps))

    def close(self) -> None:
        self._env.close()


def check_episodes(env: DictConfig) -> None:
    """The checks of ``env.max_steps`` and ``env.num_robots`` that every task shares."""
    require(env.max_steps >= 1, "env.max_steps", ">= 1", env.max_steps)
    require(env.num_robots >= 1, "env.num_robots", ">= 1", env.num_robots)
