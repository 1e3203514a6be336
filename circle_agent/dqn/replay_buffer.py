"""Replay buffers: torchrl ``TensorDictReplayBuffer`` with uniform or prioritized sampling,
or the hindsight buffer of ``her.py`` for goal-conditioned tasks.

The ``replay_buffer`` config group (schemas, checks, builders) is :data:`REPLAY_BUFFERS`;
torchrl is imported when a buffer is built, so that the config loads without it.
:func:`store` puts a collector batch into any of them.
"""

from __future__ import annotations

import warnings
from collections.abc import Iterator
from dataclasses import dataclass
from enum import Enum
from typing import TYPE_CHECKING, Any

from omegaconf import DictConfig

from circle_agent.common.options import ConfigError, Option, OptionGroup, require
from circle_agent.dqn.keys import TRANSITION_KEYS

if TYPE_CHECKING:
    from tensordict import TensorDictBase
    from torchrl.data import TensorDictReplayBuffer
    from torchrl.data.replay_buffers.samplers import Sampler

    from circle_agent.dqn.n_step import NStepTransitions

PRIORITY_KEY = "td_error"
"""Where ``DQNLoss`` writes each sample's (squared) TD error."""


def replay_sample(buffer: TensorDictReplayBuffer, count: int) -> TensorDictBase | None:
    """``count`` batches of ``buffer.batch_size`` transitions drawn at once, one after
    the other in a single sample; ``None`` for a sampler that must draw each batch when
    it is needed (prioritized replay, whose priorities change after every update).

    torchrl's ``RandomSampler`` draws a batch's indices with one ``torch.randint``, so
    one draw of ``count`` batches gives the same indices in the same order as ``count``
    draws (``tests/dqn/test_replay_and_collectors.py``).
    """
    from torchrl.data.replay_buffers.samplers import RandomSampler

    if type(buffer.sampler) is not RandomSampler:
        return None
    with warnings.catch_warnings():
        # One sample of count * batch_size differs from the buffer's batch size, on purpose.
        warnings.filterwarnings("ignore", message="Got conflicting batch_sizes")
        return buffer.sample(buffer.batch_size * count)


def replay_batches(buffer: TensorDictReplayBuffer, count: int) -> Iterator[TensorDictBase]:
    """``count`` batches of ``buffer.batch_size`` transitions, one after the other.

    Drawn together by :func:`replay_sample` where the sampler allows it (several
    times faster than ``count`` samples, BENCHMARKS.md), else one by one.
    """
    samples = replay_sample(buffer, count)
    if samples is None:
        for _ in range(count):
            yield buffer.sample()
        return
    yield from samples.split(buffer.batch_size)


def update_priorities(buffer: TensorDictReplayBuffer, batch: TensorDictBase) -> None:
    """New priorities for a sampled ``batch`` from the TD errors the loss wrote into it
    (nothing to do for a buffer without priorities)."""
    from circle_agent.dqn.prioritized_sampler import ProportionalPrioritizedSampler

    if isinstance(buffer.sampler, ProportionalPrioritizedSampler):
        buffer.update_priority(batch["index"], batch[PRIORITY_KEY])


def transitions(data: TensorDictBase) -> TensorDictBase:
    """The collected ``data`` flattened to one transition per row, DQN keys only."""
    return data.reshape(-1).select(*TRANSITION_KEYS)


def store(buffer: Any, data: TensorDictBase, n_step: NStepTransitions | None = None) -> None:
    """Put a collector batch ``[..., num_envs, T]`` into ``buffer``: the hindsight buffer
    takes it as ``[rows, T]`` (it keeps each robot's steps in order), the others its
    transitions, or with ``n_step`` its n-step transitions (``n_step.py``)."""
    if getattr(buffer, "takes_collector_batches", False):
        buffer.extend(data.reshape(-1, data.shape[-1]))
    elif n_step is None:
        buffer.extend(transitions(data))
    else:
        rows = n_step(data.reshape(-1, data.shape[-1]).select(*TRANSITION_KEYS))
        if rows is not None:
            buffer.extend(rows.reshape(-1))


# ---------------------------------------------------------------- the replay_buffer group


@dataclass
class ReplayBufferConfig:
    """``replay_buffer=uniform``: ``TensorDictReplayBuffer`` on ``LazyTensorStorage``
    (``GatheringStorage``, which gathers sampled rows with ``index_select``)."""

    kind: str = "uniform"
    size: int = 100_000
    batch_size: int = 256


@dataclass
class PrioritizedReplayBufferConfig(ReplayBufferConfig):
    """``replay_buffer=prioritized``: ``TensorDictPrioritizedReplayBuffer``."""

    kind: str = "prioritized"
    alpha: float = 0.6
    beta: float = 0.4


class Strategy(Enum):
    """Where a relabelled transition's goal comes from (torchrl's ``HindsightStrategy``)."""

    future = "future"
    final = "final"
    episode = "episode"
    random = "random"


@dataclass
class HindsightReplayBufferConfig(ReplayBufferConfig):
    """``replay_buffer=her``: hindsight relabelling of a goal-conditioned task (``her.py``)."""

    kind: str = "her"
    her_ratio: float = 0.8
    strategy: Strategy = Strategy.future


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


def _check_her(rb: DictConfig) -> None:
    require(0 <= rb.her_ratio <= 1, "replay_buffer.her_ratio", "in [0, 1]", rb.her_ratio)


def _buffer(rb_cfg: DictConfig, sampler: Sampler | None = None) -> TensorDictReplayBuffer:
    from torchrl.data import TensorDictReplayBuffer

    from circle_agent.dqn.gathering_storage import GatheringStorage

    return TensorDictReplayBuffer(
        storage=GatheringStorage(max_size=rb_cfg.size),
        sampler=sampler,
        batch_size=rb_cfg.batch_size,
        priority_key=PRIORITY_KEY,
    )


def _uniform(
    rb_cfg: DictConfig, num_envs: int, goals: Any, returns: tuple[int, float]
) -> TensorDictReplayBuffer:
    return _buffer(rb_cfg)


def _prioritized(
    rb_cfg: DictConfig, num_envs: int, goals: Any, returns: tuple[int, float]
) -> TensorDictReplayBuffer:
    from circle_agent.dqn.prioritized_sampler import ProportionalPrioritizedSampler

    return _buffer(rb_cfg, ProportionalPrioritizedSampler(rb_cfg.size, rb_cfg.alpha, rb_cfg.beta))


def _hindsight(rb_cfg: DictConfig, num_envs: int, goals: Any, returns: tuple[int, float]) -> Any:
    from circle_agent.dqn.her import HindsightReplayBuffer

    if goals is None:
        raise ConfigError(
            "replay_buffer=her needs the goal in the observation "
            "(goal=random or goal.in_observation=true)"
        )
    if goals.sensed_perturbed:
        raise ConfigError(
            "replay_buffer=her relabels from the collected positions, which env.randomize "
            "perturbs: leave env.randomize.position_noise, heading_noise and drift null"
        )
    return HindsightReplayBuffer(
        rb_cfg.size - rb_cfg.size % num_envs,
        num_envs,
        reward_fn=goals.reward,
        observe=goals.observe,
        achieved_goal=goals.achieved_goal,
        batch_size=rb_cfg.batch_size,
        her_ratio=rb_cfg.her_ratio,
        strategy=rb_cfg.strategy.name,
        goal_key=goals.goal_key,
        motion_key=goals.motion_key,
        n_steps=returns[0],
        gamma=returns[1],
    )


REPLAY_BUFFERS = OptionGroup(
    "replay_buffer",
    {
        "uniform": Option(ReplayBufferConfig, _uniform),
        "prioritized": Option(PrioritizedReplayBufferConfig, _prioritized, _check_prioritized),
        "her": Option(HindsightReplayBufferConfig, _hindsight, _check_her),
    },
    check=_check_sizes,
)


def make_replay_buffer(
    rb_cfg: DictConfig,
    num_envs: int = 1,
    goals: Any = None,
    returns: tuple[int, float] = (1, 0.99),
) -> Any:
    """The ``replay_buffer`` group's buffer. ``num_envs``: the first dimension of the
    collector's batches; ``goals``: a goal-conditioned task's functions (the
    ``achieved_goal``, ``reward``, ``observe``, ``goal_key`` and ``motion_key`` of
    ``Task.goal_functions()``), which ``replay_buffer=her`` needs; ``returns``:
    ``(loss.n_steps, loss.gamma)``, with which the hindsight buffer forms n-step
    transitions after relabelling (the other buffers store what they are given)."""
    return REPLAY_BUFFERS.build(rb_cfg, num_envs, goals, returns)
