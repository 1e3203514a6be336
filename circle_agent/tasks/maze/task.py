"""``MazeTask``: a maze of the talk trained through the DQN pipeline (``env=maze1d|maze2d``)."""

from __future__ import annotations

from pathlib import Path

import torch
from omegaconf import DictConfig
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase
from torchrl.envs import TransformedEnv

from circle_agent.tasks.base import Task
from circle_agent.tasks.evaluation import Evaluation
from circle_agent.tasks.maze.config import MazeEnvConfig, check_maze_env
from circle_agent.tasks.maze.env import MazeEnv
from circle_agent.tasks.maze.layouts import MazeLayout, make_layout
from circle_agent.tasks.maze.metrics import MazeMetrics, q_table, shortest_steps
from circle_agent.tasks.transforms import finish_env

__all__ = ["MazeEnvConfig", "MazeTask", "check_maze_env"]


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
        from circle_agent.tasks.maze.pictures import plot_q_table  # matplotlib: when drawn

        return plot_q_table(self.layout, q_table(policy, self.layout), path)
