"""The exploration modules of the ``exploration`` group (``dqn/exploration.py`` builds them).

Kept apart from the group's schemas so that the config (and ``--help``)
loads without torchrl.
"""

from __future__ import annotations

import numpy as np
import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase
from torchrl.envs.utils import ExplorationType, exploration_type
from torchrl.modules import EGreedyModule

from circle_agent.common.perlin import PerlinNoise
from circle_agent.dqn.keys import EPSILON_KEY
from circle_agent.tasks.transforms import EPISODE_KEY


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
