"""Replay buffers: torchrl ``TensorDictReplayBuffer`` (uniform) or its prioritized twin."""

from __future__ import annotations

from omegaconf import DictConfig
from tensordict import TensorDictBase
from torchrl.data import (
    LazyTensorStorage,
    TensorDictPrioritizedReplayBuffer,
    TensorDictReplayBuffer,
)

TRANSITION_KEYS = (
    "observation",
    "action",
    ("next", "observation"),
    ("next", "reward"),
    ("next", "done"),
    ("next", "terminated"),
)
"""What DQN needs of a step; the rest of the collected data is not stored."""


def make_replay_buffer(rb_cfg: DictConfig) -> TensorDictReplayBuffer:
    """``replay_buffer=uniform`` or ``replay_buffer=prioritized`` on a lazy tensor storage."""
    storage = LazyTensorStorage(max_size=rb_cfg.size)
    if rb_cfg.kind == "prioritized":
        return TensorDictPrioritizedReplayBuffer(
            alpha=rb_cfg.alpha,
            beta=rb_cfg.beta,
            storage=storage,
            batch_size=rb_cfg.batch_size,
            priority_key="td_error",
        )
    return TensorDictReplayBuffer(storage=storage, batch_size=rb_cfg.batch_size)


def transitions(data: TensorDictBase) -> TensorDictBase:
    """The collected ``data`` flattened to one transition per row, DQN keys only."""
    return data.reshape(-1).select(*TRANSITION_KEYS)
