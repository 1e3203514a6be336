"""``MazeTask``: a maze of the talk trained through the DQN pipeline (``env=maze1d|maze2d``)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import torch
from omegaconf import DictConfig
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase
from torchrl.envs import TransformedEnv

from circle_agent.common.options import ConfigError
from circle_agent.tasks.base import EnvConfig, Task, check_episodes
from circle_agent.tasks.evaluation import Evaluation
from circle_agent.tasks.maze.env import MazeEnv
from circle_agent.tasks.maze.layouts import MazeLayout, make_layout
from circle_agent.tasks.maze.metrics import MazeMetrics, q_table, shortest_steps
from circle_agent.tasks.maze.pictures import plot_q_table
from circle_agent.tasks.transforms import finish_env


@dataclass
class MazeEnvConfig(EnvConfig):
    """A maze of the talk (``circle_agent/maze``), trained through the DQN pipeline."""

    name: str = "maze"
    layout: str = "1d"
    targets: list[list[int]] = field(default_factory=lambda: [[5, 0]])
    random_start: bool = True
    max_steps: int = 20
    num_robots: int = 8


def check_maze_env(env: DictConfig) -> None:
    try:
        make_layout(env.layout, env.targets)
    except ValueError as error:
        raise ConfigError(f"env.{str(error).removeprefix('maze.')}") from None
    check_episodes(env)


class MazeTask(Task):
    """Walkers in a maze: one-hot states, unit moves, reward 1 at a target.

    The observation is the one-hot state, written by :class:`MazeEnv` itself.
    """

    name = "maze"

    def __init__(
        self, env_cfg: DictConfig, reward_cfg: DictConfig, eval_cfg: DictConfig, goal_cfg=None
    ):
        """``reward_cfg`` and ``goal_cfg`` (the TurtleBot's groups) are not used here."""
        super().__init__(env_cfg, eval_cfg)
        self.layout: MazeLayout = make_layout(env_cfg.layout, env_cfg.targets)
        self.observation_size = self.layout.n_states
        self.n_actions = len(self.layout.actions)

    def make_env(
        self, *, evaluation: bool = False, max_steps: int | None = None, seed: int | None = None
    ) -> TransformedEnv:
        """``env.num_robots`` walkers at once; evaluation walks one walker from the
        start, ``eval.steps`` at most."""
        base = MazeEnv(
            self.layout,
            batch_size=1 if evaluation else self.env_cfg.num_robots,
            random_start=self.env_cfg.random_start and not evaluation,
        )
        if max_steps is None:
            max_steps = self.eval_cfg.steps if evaluation else self.env_cfg.max_steps
        return finish_env(TransformedEnv(base), max_steps, seed)

    def evaluation_of(self, rollout: TensorDictBase) -> Evaluation:
        states = torch.cat([rollout["state"][:1], rollout["next", "state"]]).numpy()
        reached = bool(rollout["next", "terminated"][-1])
        metrics = MazeMetrics(
            steps=len(rollout), reached_target=reached, shortest_steps=shortest_steps(self.layout)
        )
        return Evaluation(float(rollout["next", "reward"].sum()), metrics, states)

    def evaluation_figure(
        self, evaluation: Evaluation, path: Path, policy: TensorDictModuleBase, title: str
    ) -> Path:
        """The Q table the policy has learned."""
        return plot_q_table(self.layout, q_table(policy, self.layout), path)
