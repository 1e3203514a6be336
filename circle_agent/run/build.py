"""The DQN components of a run, built from the root config and the task's specs.

Each factory takes its own config group; these few lines hand each one its
group and the task's facts, in the order a run builds them (the network's
initial weights draw from torch's generator, seeded just before).
"""

from __future__ import annotations

from omegaconf import DictConfig
from tensordict.nn import TensorDictModuleBase

from circle_agent.dqn.agent import Agent, make_agent
from circle_agent.dqn.exploration import make_exploration
from circle_agent.dqn.network import make_q_network
from circle_agent.tasks.base import Task


def build_agent(cfg: DictConfig, task: Task) -> Agent:
    """A fresh Q network for ``task`` and the agent that trains it."""
    q_network = make_q_network(cfg.network, task.observation_size, task.n_actions)
    return make_agent(cfg.loss, cfg.optim, q_network)


def build_exploration(cfg: DictConfig, task: Task) -> TensorDictModuleBase:
    """The configured exploration module over ``task``'s actions."""
    return make_exploration(cfg.exploration, task.n_actions, task.action_values, seed=cfg.seed)
