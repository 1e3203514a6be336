"""Replay buffers: torchrl ``TensorDictReplayBuffer`` with uniform or prioritized sampling.

The ``replay_buffer`` config group (schemas, checks, builders) is :data:`REPLAY_BUFFERS`;
torchrl is imported when a buffer is built, so that the config loads without it.
"""

from __future__ import annotations

import warnings
from collections.abc import Iterator
from dataclasses import dataclass
from typing import TYPE_CHECKING

from omegaconf import DictConfig

from circle_agent.common.options import Option, OptionGroup, require

if TYPE_CHECKING:
    from tensordict import TensorDictBase
    from torchrl.data import TensorDictReplayBuffer
    from torchrl.data.replay_buffers.samplers import Sampler

TRANSITION_KEYS = (
    "observation",
    "action",
    ("next", "observation"),
    ("next", "reward"),
    ("next", "done"),
    ("next", "terminated"),
)
"""What DQN needs of a step; the rest of the collected data is not stored."""

PRIORITY_KEY = "td_error"
"""Where ``DQNLoss`` writes each sample's (squared) TD error."""


def replay_batches(buffer: TensorDictReplayBuffer, count: int) -> Iterator[TensorDictBase]:
    """``count`` batches of ``buffer.batch_size`` transitions, one after the other.

    Uniform sampling (torchrl's ``RandomSampler``) draws each batch's indices
    with one ``torch.randint``; one draw of ``count`` batches gives the same
    indices in the same order (``tests/dqn/test_replay_and_collectors.py``), and
    gathers them from the storage once, several times faster than ``count``
    samples (BENCHMARKS.md). Other samplers (prioritized replay, whose priorities
    change after every update) draw each batch when it is needed.
    """
    from torchrl.data.replay_buffers.samplers import RandomSampler

    size = buffer.batch_size
    if type(buffer.sampler) is not RandomSampler:
        for _ in range(count):
            yield buffer.sample()
        return
    with warnings.catch_warnings():
        # One sample of count * batch_size differs from the buffer's batch size, on purpose.
        warnings.filterwarnings("ignore", message="Got conflicting batch_sizes")
        batches = buffer.sample(size * count)
    yield from batches.split(size)


def update_priorities(buffer: TensorDictReplayBuffer, batch: TensorDictBase) -> None:
    """New priorities for a sampled ``batch`` from the TD errors the loss wrote into it
    (nothing to do for a buffer without priorities)."""
    from circle_agent.dqn.prioritized_sampler import ProportionalPrioritizedSampler

    if isinstance(buffer.sampler, ProportionalPrioritizedSampler):
        buffer.update_priority(batch["index"], batch[PRIORITY_KEY])


def transitions(data: TensorDictBase) -> TensorDictBase:
    """The collected ``data`` flattened to one transition per row, DQN keys only."""
    return data.reshape(-1).select(*TRANSITION_KEYS)


# ---------------------------------------------------------------- the replay_buffer group


@dataclass
class ReplayBufferConfig:
    """``replay_buffer=uniform``: ``TensorDictReplayBuffer`` on ``LazyTensorStorage``."""

    kind: str = "uniform"
    size: int = 100_000
    batch_size: int = 256


@dataclass
class PrioritizedReplayBufferConfig(ReplayBufferConfig):
    """``replay_buffer=prioritized``: ``TensorDictPrioritizedReplayBuffer``."""

    kind: str = "prioritized"
    alpha: float = 0.6
    beta: float = 0.4


def _check_sizes(rb: DictConfig) -> None:
    require(rb.batch_size >= 1, "replay_buffer.batch_size", ">= 1", rb.batch_size)
    require(
        rb.size >= rb.batch_size,
        "replay_buffer.batch_size",
        f"<= replay_buffer.size = {rb.size}",
        rb.batch_size,
    )


def _check_prioritized(rb: DictConfig) -> None:
    require(rb.alpha >= 0, "replay_buffer.alpha", ">= 0", rb.alpha)
    require(0 <= rb.beta <= 1, "replay_buffer.beta", "in [0, 1]", rb.beta)


def _buffer(rb_cfg: DictConfig, sampler: Sampler | None = None) -> TensorDictReplayBuffer:
    from torchrl.data import LazyTensorStorage, TensorDictReplayBuffer

    return TensorDictReplayBuffer(
        storage=LazyTensorStorage(max_size=rb_cfg.size),
        sampler=sampler,
        batch_size=rb_cfg.batch_size,
        priority_key=PRIORITY_KEY,
    )


def _prioritized(rb_cfg: DictConfig) -> TensorDictReplayBuffer:
    from circle_agent.dqn.prioritized_sampler import ProportionalPrioritizedSampler

    return _buffer(rb_cfg, ProportionalPrioritizedSampler(rb_cfg.size, rb_cfg.alpha, rb_cfg.beta))


REPLAY_BUFFERS = OptionGroup(
    "replay_buffer",
    {
        "uniform": Option(ReplayBufferConfig, _buffer),
        "prioritized": Option(PrioritizedReplayBufferConfig, _prioritized, _check_prioritized),
    },
    check=_check_sizes,
)


def make_replay_buffer(rb_cfg: DictConfig) -> TensorDictReplayBuffer:
    """``replay_buffer=uniform`` or ``replay_buffer=prioritized`` on a lazy tensor storage."""
    return REPLAY_BUFFERS.build(rb_cfg)
