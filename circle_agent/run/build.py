"""The task and DQN's parts for it, built from the root config (:func:`build_learner`).

Each factory takes its own config group; :func:`build_learner` hands each one its
group and the task's facts, in the order a run builds them (the network's initial
weights draw from torch's generator, seeded just before by :func:`seed_everything`).
"""

from __future__ import annotations

import random
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch
from omegaconf import DictConfig
from tensordict.nn import TensorDictModuleBase

from circle_agent.dqn.agent import Agent, make_agent
from circle_agent.dqn.egreedy_policy import make_exploration_policy
from circle_agent.dqn.exploration import make_exploration
from circle_agent.dqn.n_step import NStepTransitions, make_n_step
from circle_agent.dqn.network import make_q_network
from circle_agent.dqn.replay_buffer import make_replay_buffer
from circle_agent.tasks.base import Task
from circle_agent.tasks.registry import make_task


def seed_everything(seed: int) -> None:
    """Python's, NumPy's and torch's generators, before a run builds anything."""
    random.seed(seed)
    np.random.seed(seed)
    torch.manual_seed(seed)


STACKED_WORKERS = ("multi", "ray")
"""Collectors whose batches stack their workers' batches in worker order,
``[workers, num_envs, T]`` (``MultiSyncCollector``; ``RayCollector`` gathered in sync),
which ``store`` flattens to ``[workers * num_envs, T]``: every batch holds the same
robots in the same rows."""


@dataclass
class Learner:
    """What DQN's loop drives: the task, the agent (Q network, loss, optimiser), the
    exploration module and the collector's policy over both, the replay buffer, and
    what turns batches into n-step transitions (``None`` for one-step returns)."""

    task: Task
    agent: Agent
    exploration: TensorDictModuleBase
    policy: TensorDictModuleBase
    buffer: Any
    n_step: NStepTransitions | None


def build_learner(cfg: DictConfig, task: Task | None = None) -> Learner:
    """The run's task (``task``, if given, stands in for it) and its DQN parts.

    The replay buffer gets one row per robot of a batch (every collector keeps the same
    robots in the same rows; ``STACKED_WORKERS`` stack their workers' robots) and, for
    ``replay_buffer=her``, the task's goal functions.
    """
    task = make_task(cfg) if task is None else task
    q_network = make_q_network(
        cfg.network, task.observation_size, task.n_actions, task.position_frames
    )
    agent = make_agent(cfg.loss, cfg.optim, q_network)
    n_step = make_n_step(cfg.loss, cfg.replay_buffer)
    exploration = make_exploration(
        cfg.exploration, task.n_actions, task.action_values, seed=cfg.seed
    )
    policy = make_exploration_policy(q_network, exploration)
    col = cfg.collector
    rows = task.num_envs * (col.num_workers if col.kind in STACKED_WORKERS else 1)
    returns = (cfg.loss.n_steps, cfg.loss.gamma)
    buffer = make_replay_buffer(cfg.replay_buffer, rows, task.goal_functions(), returns)
    return Learner(task, agent, exploration, policy, buffer, n_step)
