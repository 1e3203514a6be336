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
The ``exploration`` config group (schemas, checks, builders) is :data:`EXPLORATIONS`.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

import numpy as np
import torch
from omegaconf import MISSING, DictConfig
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase, TensorDictSequential
from torchrl.envs.utils import ExplorationType, exploration_type
from torchrl.modules import EGreedyModule, QValueActor

from circle_agent.common.options import ConfigError, Option, OptionGroup, require
from circle_agent.dqn.egreedy_policy import EGreedyQPolicy
from circle_agent.dqn.network import action_spec
from circle_agent.noise import PerlinNoise
from circle_agent.tasks.transforms import EPISODE_KEY

EPSILON_KEY = "epsilon"
"""Where the episode-driven modules record the epsilon they applied."""


def episode_epsilon(
    episode: torch.Tensor,
    profile: str,
    eps_init: float,
    eps_end: float,
    episodes: int,
) -> torch.Tensor:
    """Epsilon of each episode index: ``linear`` from ``eps_init`` to ``eps_end`` over
    ``episodes``, or ``exponential``: ``eps_end + (eps_init - eps_end) * exp(-5 e / episodes)``
    (within 1 % of ``eps_end`` after ``episodes``)."""
    progress = episode.double() / episodes
    if profile == "linear":
        value = eps_init - (eps_init - eps_end) * progress.clamp(max=1.0)
    else:
        value = eps_end + (eps_init - eps_end) * torch.exp(-5.0 * progress)
    return value.float()


class FrameEGreedyModule(EGreedyModule):
    """torchrl's ``EGreedyModule`` whose ``step(frames)`` takes microseconds.

    torchrl anneals with a few tensor operations per frame, milliseconds per
    batch (BENCHMARKS.md), and goes on doing so once epsilon has reached
    ``eps_end``. This ``step`` does the same float32 arithmetic on numpy
    scalars, so epsilon is the same bit for bit, and stops at ``eps_end``.
    """

    def step(self, frames: int = 1) -> None:
        decrement = ((self.eps_init - self.eps_end) / self.annealing_num_steps).item()
        decrement, end, eps = (
            np.float32(value) for value in (decrement, self.eps_end.item(), self.eps.item())
        )
        for _ in range(frames):
            eps = max(end, eps - decrement)
            if eps == end:
                break
        self.eps.data.fill_(float(eps))


class EpisodeEGreedyModule(TensorDictModuleBase):
    """Epsilon-greedy with epsilon per environment from its episode index.

    ``random_actions`` restricts the random branch to some action indices
    (the directional bias); ``noise`` replaces the uniform draw by a Perlin
    walk over the omega grid.
    """

    def __init__(
        self,
        n_actions: int,
        profile: str,
        eps_init: float,
        eps_end: float,
        episodes: int,
        random_actions: torch.Tensor | None = None,
        noise: PerlinWalk | None = None,
    ):
        super().__init__()
        self.in_keys = ["action", EPISODE_KEY]
        self.out_keys = ["action", EPSILON_KEY]
        self.profile, self.episodes = profile, episodes
        self.register_buffer("eps_init", torch.tensor(float(eps_init)))
        self.register_buffer("eps_end", torch.tensor(float(eps_end)))
        self.register_buffer("eps", torch.tensor(float(eps_init)))
        allowed = torch.arange(n_actions) if random_actions is None else random_actions
        self.register_buffer("random_actions", allowed.long())
        self.noise = noise

    def step(self, frames: int = 1) -> None:
        """Nothing to do per frame: epsilon follows the episodes in the data."""

    def epsilon(self, episode: torch.Tensor) -> torch.Tensor:
        return episode_epsilon(
            episode, self.profile, float(self.eps_init), float(self.eps_end), self.episodes
        )

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        if exploration_type() not in (ExplorationType.RANDOM, None):
            return tensordict
        action = tensordict.get("action")
        episode = tensordict.get(EPISODE_KEY).reshape(action.shape)
        eps = self.epsilon(episode)
        # torch's global generator: seeded by the run, saved in checkpoints.
        explore = torch.rand(action.shape) < eps
        if self.noise is not None:
            random_action = self.noise.actions(tensordict, episode)
        else:
            random_action = self.random_actions[
                torch.randint(len(self.random_actions), action.shape)
            ]
        tensordict.set("action", torch.where(explore, random_action, action))
        tensordict.set(EPSILON_KEY, eps.unsqueeze(-1))
        self.eps.copy_(eps.mean())
        return tensordict


class PerlinWalk(torch.nn.Module):
    """Omega from Perlin noise of the step count, snapped to the omega grid.

    The noise is 2-D: time (``step * frequency`` lattice cells) along x, and
    one row per environment (its position in the batch) and episode along y,
    so every stream has gradients of its own.
    """

    def __init__(self, grid: torch.Tensor, frequency: float, amplitude: float, seed: int = 0):
        super().__init__()
        self.register_buffer("grid", grid.double())
        self.frequency, self.amplitude = frequency, amplitude
        self.perlin = PerlinNoise(2, seed)

    def omega(self, step: torch.Tensor, episode: torch.Tensor) -> torch.Tensor:
        env_index = torch.arange(step.numel()).reshape(step.shape).double()
        row = 0.5 + 7.0 * env_index + 131.0 * episode.double()
        where = torch.stack([step.double() * self.frequency, row], dim=-1)
        value = self.amplitude * self.perlin(where)
        return value.clamp(float(self.grid[0]), float(self.grid[-1]))

    def actions(self, tensordict: TensorDictBase, episode: torch.Tensor) -> torch.Tensor:
        step = tensordict.get("step_count").reshape(episode.shape)
        omega = self.omega(step, episode)
        return (omega.unsqueeze(-1) - self.grid).abs().argmin(-1)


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


def make_exploration_policy(
    q_network: QValueActor, exploration: TensorDictModuleBase
) -> TensorDictSequential:
    """Greedy actor followed by the exploration module: the collector's policy.

    Epsilon-greedy over frames gets :class:`~circle_agent.dqn.egreedy_policy.EGreedyQPolicy`,
    the same composition in one module.
    """
    if isinstance(exploration, EGreedyModule) and type(q_network) is QValueActor:
        return EGreedyQPolicy(q_network, exploration)
    return TensorDictSequential(q_network, exploration)
