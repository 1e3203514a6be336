"""Row 7: one optimisation step (sample, loss, backward, Adam, target update), the
project's and torchrl's reference, beside plain PyTorch; the replay buffer's memory."""

from __future__ import annotations

import copy
import itertools
from collections.abc import Callable

import torch
from omegaconf import DictConfig
from tensordict import TensorDict

from circle_agent.dqn.replay_buffer import make_replay_buffer
from circle_agent.run.build import build_learner
from circle_agent.tasks.registry import make_task


def plain_update_step(cfg: DictConfig) -> Callable[[], int]:
    """The same double-DQN math in plain PyTorch: the floor for this CPU."""
    task = make_task(cfg)
    sizes = [task.observation_size, *cfg.network.num_cells, task.n_actions]
    layers: list[torch.nn.Module] = []
    for fan_in, fan_out in itertools.pairwise(sizes):
        layers += [torch.nn.Linear(fan_in, fan_out), torch.nn.ReLU()]
    online = torch.nn.Sequential(*layers[:-1])
    target = copy.deepcopy(online)
    optimizer = torch.optim.Adam(online.parameters(), lr=cfg.optim.lr)
    size, batch = cfg.replay_buffer.size, cfg.replay_buffer.batch_size
    obs = torch.randn(size, sizes[0])
    next_obs = torch.randn(size, sizes[0])
    action = torch.randint(sizes[-1], (size,))
    reward = torch.rand(size)
    terminal = torch.zeros(size, dtype=torch.bool)
    gamma, tau = cfg.loss.gamma, cfg.loss.tau

    def step() -> None:
        index = torch.randint(size, (batch,))
        q = online(obs[index]).gather(1, action[index, None]).squeeze(1)
        with torch.no_grad():
            best = online(next_obs[index]).argmax(1, keepdim=True)
            next_q = target(next_obs[index]).gather(1, best).squeeze(1)
            y = reward[index] + gamma * (~terminal[index]) * next_q
        loss = (q - y).pow(2).mean()
        optimizer.zero_grad(set_to_none=True)
        loss.backward()
        torch.nn.utils.clip_grad_norm_(online.parameters(), cfg.optim.max_grad_norm or 1e9)
        optimizer.step()
        with torch.no_grad():
            for p, p_target in zip(online.parameters(), target.parameters(), strict=True):
                p_target.lerp_(p, tau)

    return step


def project_update_step(cfg: DictConfig, reference: bool = False) -> Callable[[], None]:
    """The training loop's updates of one collected batch: ``optim.updates_per_batch``
    replay samples and ``Agent.update`` calls (time it, then divide by that count).

    ``reference``: torchrl's ``DQNLoss`` and ``SoftUpdate`` as they are
    (``loss.fast=false``) and one ``buffer.sample()`` per update, as before the
    fast path existed.
    """
    cfg = cfg.copy()
    cfg.loss.fast = cfg.loss.fast and not reference
    task = make_task(cfg)
    agent = build_learner(cfg, task).agent
    buffer = make_replay_buffer(cfg.replay_buffer)
    buffer.extend(random_transitions(cfg.replay_buffer.size, task.observation_size, task.n_actions))
    count = cfg.optim.updates_per_batch

    def step() -> None:
        if reference:
            for _ in range(count):
                agent.update(buffer.sample())
        else:
            agent.learn(buffer, count)

    return step


def random_transitions(size: int, dim: int, n_actions: int) -> TensorDict:
    """``size`` made-up transitions with the keys the replay buffer stores."""
    return TensorDict(
        {
            "observation": torch.randn(size, dim),
            "action": torch.randint(n_actions, (size,)),
            "next": {
                "observation": torch.randn(size, dim),
                "reward": torch.rand(size, 1),
                "done": torch.zeros(size, 1, dtype=torch.bool),
                "terminated": torch.zeros(size, 1, dtype=torch.bool),
            },
        },
        batch_size=[size],
    )


def replay_buffer_mb(cfg: DictConfig) -> float:
    """Memory of the replay buffer's storage at its capacity (``replay_buffer.size``)."""
    task = make_task(cfg)
    buffer = make_replay_buffer(cfg.replay_buffer)
    buffer.extend(random_transitions(1, task.observation_size, task.n_actions))
    return buffer.storage._storage.bytes() / 2**20
