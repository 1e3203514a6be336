"""The DQN components of a run, built from the root config and the task's specs.

Each factory takes its own config group; these few lines hand each one its
group and the task's facts, in the order a run builds them (the network's
initial weights draw from torch's generator, seeded just before).
"""

from __future__ import annotations

import random

import numpy as np
import torch
from omegaconf import DictConfig
from tensordict.nn import TensorDictModuleBase

from circle_agent.common.options import require
from circle_agent.dqn.agent import Agent, make_agent
from circle_agent.dqn.collector import collected_frames
from circle_agent.dqn.exploration import make_exploration
from circle_agent.dqn.n_step import NStepTransitions
from circle_agent.dqn.network import make_q_network
from circle_agent.dqn.replay_buffer import make_replay_buffer
from circle_agent.tasks.base import Task


def seed_everything(seed: int) -> None:
    """Python's, NumPy's and torch's generators, before a run builds anything."""
    random.seed(seed)
    np.random.seed(seed)
    torch.manual_seed(seed)


def build_agent(cfg: DictConfig, task: Task) -> Agent:
    """A fresh Q network for ``task`` and the agent that trains it over the run's budget."""
    require(
        cfg.network.difference_gain is None or (task.position_frames or 0) >= 2,
        "network.difference_gain",
        "null unless the observation is stacked positions (env.obs=xy_history, env.history >= 2)",
        cfg.network.difference_gain,
    )
    q_network = make_q_network(cfg.network, task.observation_size, task.n_actions)
    return make_agent(cfg.loss, cfg.optim, q_network, collected_frames(cfg.collector))


def build_exploration(cfg: DictConfig, task: Task) -> TensorDictModuleBase:
    """The configured exploration module over ``task``'s actions."""
    return make_exploration(cfg.exploration, task.n_actions, task.action_values, seed=cfg.seed)


STACKED_WORKERS = ("multi", "ray")
"""Collectors whose batches stack their workers' batches in worker order,
``[workers, num_envs, T]`` (``MultiSyncCollector``; ``RayCollector`` gathered in sync),
which ``store`` flattens to ``[workers * num_envs, T]``: every batch holds the same
robots in the same rows."""


def build_replay_buffer(cfg: DictConfig, task: Task):
    """The configured replay buffer for ``task``'s batches (and, for ``replay_buffer=her``,
    its goal functions; the hindsight buffer keeps each robot's steps in order)."""
    col = cfg.collector
    rows = task.num_envs * (col.num_workers if col.kind in STACKED_WORKERS else 1)
    returns = (cfg.loss.n_steps, cfg.loss.gamma)
    return make_replay_buffer(cfg.replay_buffer, rows, task.goal_functions(), returns)


def build_n_step(cfg: DictConfig) -> NStepTransitions | None:
    """What turns collector batches into n-step transitions (``loss.n_steps`` > 1), or None.

    It follows each robot's steps from batch to batch: every collector keeps the same
    robots in the same rows (``STACKED_WORKERS``; ``async`` has one worker). The hindsight
    buffer stores one-step transitions and forms n-step ones after relabelling, so it
    takes none.
    """
    n_steps = cfg.loss.n_steps
    if n_steps == 1 or cfg.replay_buffer.kind == "her":
        return None
    return NStepTransitions(n_steps, cfg.loss.gamma)
