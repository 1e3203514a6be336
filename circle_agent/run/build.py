"""The DQN components of a run, built from the root config and the task's specs.

Each factory takes its own config group; these few lines hand each one its
group and the task's facts, in the order a run builds them (the network's
initial weights draw from torch's generator, seeded just before).
"""

from __future__ import annotations

from omegaconf import DictConfig
from tensordict.nn import TensorDictModuleBase

from circle_agent.common.options import require
from circle_agent.dqn.agent import Agent, make_agent
from circle_agent.dqn.exploration import make_exploration
from circle_agent.dqn.network import make_q_network
from circle_agent.dqn.replay_buffer import make_replay_buffer
from circle_agent.tasks.base import Task


def build_agent(cfg: DictConfig, task: Task) -> Agent:
    """A fresh Q network for ``task`` and the agent that trains it."""
    q_network = make_q_network(cfg.network, task.observation_size, task.n_actions)
    return make_agent(cfg.loss, cfg.optim, q_network)


def build_exploration(cfg: DictConfig, task: Task) -> TensorDictModuleBase:
    """The configured exploration module over ``task``'s actions."""
    return make_exploration(cfg.exploration, task.n_actions, task.action_values, seed=cfg.seed)


def build_replay_buffer(cfg: DictConfig, task: Task):
    """The configured replay buffer for ``task``'s batches (and, for ``replay_buffer=her``,
    its goal functions).

    A ``collector=multi`` batch stacks its workers' envs, ``[workers, num_envs, T]``,
    which ``store`` flattens to ``[workers * num_envs, T]``. Async and Ray batches come
    from one worker at a time; with several workers the same rows would hold several
    workers' robots, so the hindsight buffer takes one worker only.
    """
    col, workers = cfg.collector, cfg.collector.num_workers
    if cfg.replay_buffer.kind == "her":
        require(
            col.kind in ("sync", "multi") or workers == 1,
            "collector.num_workers",
            f"1 with replay_buffer=her and collector={col.kind}",
            workers,
        )
    rows = task.num_envs * (workers if col.kind == "multi" else 1)
    return make_replay_buffer(cfg.replay_buffer, rows, task.goal_functions())
