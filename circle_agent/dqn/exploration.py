"""Exploration modules appended to the greedy Q-value actor.

* ``egreedy_frames``: torchrl's ``EGreedyModule``, epsilon linear in frames
  (:class:`FrameEGreedyModule`: the same, annealed faster).
* ``egreedy_episodes``: epsilon a function of each environment's episode
  index (the report's Fig. 4), read from the ``episode`` key that
  :class:`~circle_agent.tasks.transforms.EpisodeCounter` puts in the data.
* ``directional``: the report's "directional bias" (Sec. 3.2.1): the random
  branch draws only omegas of one sign (omega in [0, 1] by default), for the
  whole episode.
* ``perlin``: when exploring, omega follows 1-D Perlin noise of the step
  count (an independent stream per environment and episode), snapped to the
  action grid: smooth arcs instead of jitter.

All explore only under ``ExplorationType.RANDOM`` (the collector's default)
and act greedily under ``DETERMINISTIC``. Every module offers ``eps`` (the
current random-action probability) and ``step(frames)``. The episode-driven
ones are written here because torchrl's ``EGreedyModule`` anneals one global
epsilon per frame, which cannot follow each environment's own episodes.
The ``exploration`` config group (schemas, checks, builders) is :data:`EXPLORATIONS`;
the modules themselves are in ``dqn/exploration_modules.py``, imported when
one is built, so that the config loads without torchrl.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from enum import Enum
from typing import TYPE_CHECKING, Any

import torch
from omegaconf import MISSING, DictConfig

from circle_agent.common.options import ConfigError, Option, OptionGroup, require
from circle_agent.dqn.keys import EPSILON_KEY

if TYPE_CHECKING:
    from tensordict import TensorDictBase
    from tensordict.nn import TensorDictModuleBase

    from circle_agent.dqn.exploration_modules import (
        EpisodeEGreedyModule,
        FrameEGreedyModule,
        PerlinWalk,
    )

_MODULES = ("episode_epsilon", "FrameEGreedyModule", "EpisodeEGreedyModule", "PerlinWalk")


def __getattr__(name: str) -> Any:
    """The modules by their old address (``from circle_agent.dqn.exploration import ...``)."""
    if name in _MODULES:
        return getattr(importlib.import_module("circle_agent.dqn.exploration_modules"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


# ---------------------------------------------------------------- the exploration group


@dataclass
class ExplorationConfig:
    """Base of the ``exploration`` group."""

    kind: str = MISSING


@dataclass
class EGreedyFramesConfig(ExplorationConfig):
    """torchrl ``EGreedyModule``: epsilon linear in collected frames."""

    kind: str = "egreedy_frames"
    eps_init: float = 1.0
    eps_end: float = 0.05
    annealing_frames: int = 50_000


class EpsilonProfile(Enum):
    linear = "linear"
    exponential = "exponential"


@dataclass
class EGreedyEpisodesConfig(ExplorationConfig):
    """Epsilon per environment from its episode index (report Fig. 4)."""

    kind: str = "egreedy_episodes"
    profile: EpsilonProfile = EpsilonProfile.exponential
    eps_init: float = 1.0
    eps_end: float = 0.05
    episodes: int = 100


@dataclass
class DirectionalConfig(EGreedyEpisodesConfig):
    """Report Sec. 3.2.1: random omegas of one sign only (+1: omega in [0, 1])."""

    kind: str = "directional"
    sign: int = 1


@dataclass
class PerlinExplorationConfig(EGreedyEpisodesConfig):
    """Random omegas follow Perlin noise of time: ``frequency`` lattice cells per step."""

    kind: str = "perlin"
    frequency: float = 0.05
    amplitude: float = 1.5


def _check_epsilon(exploration: DictConfig) -> None:
    """Checks of every option: epsilon in [0, 1], falling."""
    for key in ("eps_init", "eps_end"):
        value = exploration[key]
        require(0 <= value <= 1, f"exploration.{key}", "in [0, 1]", value)
    require(
        exploration.eps_end <= exploration.eps_init,
        "exploration.eps_end",
        f"<= exploration.eps_init = {exploration.eps_init}",
        exploration.eps_end,
    )


def _check_frames(exploration: DictConfig) -> None:
    require(
        exploration.annealing_frames >= 1,
        "exploration.annealing_frames",
        ">= 1",
        exploration.annealing_frames,
    )


def _check_episodes(exploration: DictConfig) -> None:
    require(exploration.episodes >= 1, "exploration.episodes", ">= 1", exploration.episodes)


def _check_directional(exploration: DictConfig) -> None:
    require(exploration.sign in (-1, 1), "exploration.sign", "1 or -1", exploration.sign)
    _check_episodes(exploration)


def _check_perlin(exploration: DictConfig) -> None:
    require(exploration.frequency > 0, "exploration.frequency", "> 0", exploration.frequency)
    require(exploration.amplitude > 0, "exploration.amplitude", "> 0", exploration.amplitude)
    _check_episodes(exploration)


def _frame_egreedy(exploration: DictConfig, n_actions: int, **_) -> FrameEGreedyModule:
    from circle_agent.dqn.exploration_modules import FrameEGreedyModule
    from circle_agent.dqn.network import action_spec

    return FrameEGreedyModule(
        spec=action_spec(n_actions),
        eps_init=float(exploration.eps_init),
        eps_end=float(exploration.eps_end),
        annealing_num_steps=exploration.annealing_frames,
    )


def _episode_egreedy(
    exploration: DictConfig,
    n_actions: int,
    random_actions: torch.Tensor | None = None,
    noise: PerlinWalk | None = None,
    **_,
) -> EpisodeEGreedyModule:
    from circle_agent.dqn.exploration_modules import EpisodeEGreedyModule

    return EpisodeEGreedyModule(
        n_actions,
        profile=exploration.profile.name,
        eps_init=exploration.eps_init,
        eps_end=exploration.eps_end,
        episodes=exploration.episodes,
        random_actions=random_actions,
        noise=noise,
    )


def _grid(exploration: DictConfig, action_values: torch.Tensor | None) -> torch.Tensor:
    if action_values is None:
        raise ConfigError(f"exploration={exploration.kind}: the task's actions have no omega")
    return action_values


def _directional(exploration: DictConfig, n_actions: int, action_values=None, **_):
    # omega in [0, max] for sign +1 (the report's [0, 1] rad/s), [min, 0] for -1.
    grid = _grid(exploration, action_values)
    random_actions = torch.nonzero(grid * exploration.sign >= 0).squeeze(-1)
    return _episode_egreedy(exploration, n_actions, random_actions=random_actions)


def _perlin(exploration: DictConfig, n_actions: int, action_values=None, seed: int = 0):
    from circle_agent.dqn.exploration_modules import PerlinWalk

    grid = _grid(exploration, action_values)
    noise = PerlinWalk(grid, exploration.frequency, exploration.amplitude, seed=seed)
    return _episode_egreedy(exploration, n_actions, noise=noise)


EXPLORATIONS = OptionGroup(
    "exploration",
    {
        "egreedy_frames": Option(EGreedyFramesConfig, _frame_egreedy, _check_frames),
        "egreedy_episodes": Option(EGreedyEpisodesConfig, _episode_egreedy, _check_episodes),
        "directional": Option(DirectionalConfig, _directional, _check_directional),
        "perlin": Option(PerlinExplorationConfig, _perlin, _check_perlin),
    },
    check=_check_epsilon,
)


def make_exploration(
    exploration: DictConfig,
    n_actions: int,
    action_values: torch.Tensor | None = None,
    seed: int = 0,
) -> TensorDictModuleBase:
    """The configured exploration module over ``n_actions`` actions; ``action_values``
    (the task's omega per action) for ``directional`` and ``perlin``, ``seed`` for the noise."""
    return EXPLORATIONS.build(exploration, n_actions, action_values=action_values, seed=seed)


def follow_collected_epsilon(exploration: TensorDictModuleBase, data: TensorDictBase) -> None:
    """Episode-driven modules: ``eps`` as the batch's last step left it (its mean epsilon).

    Their forward sets ``eps`` where the robots drive; with a collector worker
    (``collector=async``) that is the worker's copy of the module, and the
    learner's copy, which is logged and checkpointed, follows the data instead.
    """
    epsilon = data.get(EPSILON_KEY, None)
    if epsilon is not None:
        exploration.eps.copy_(epsilon[..., -1, :].mean())
