"""The DQN agent from torchrl parts: loss, target updater, optimiser around a Q network.

Factories in the style of TorchRL's ``sota-implementations/dqn/utils_*.py``:
each takes its config group (``loss``, ``optim``: :data:`LOSSES`,
:data:`OPTIMS`) and what it works on, and returns a torchrl/torch object;
the training loop only wires them together. torchrl is imported when a part
is built, so that the config loads without it.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from dataclasses import dataclass
from enum import Enum
from typing import TYPE_CHECKING

import torch
from omegaconf import DictConfig
from torch import nn

from circle_agent.common.options import Option, OptionGroup, require
from circle_agent.dqn.network import action_spec, q_value_net

if TYPE_CHECKING:
    from tensordict import TensorDictBase
    from torch.optim.swa_utils import AveragedModel
    from torchrl.data import TensorDictReplayBuffer
    from torchrl.modules import QValueActor
    from torchrl.objectives import DQNLoss
    from torchrl.objectives.utils import TargetNetUpdater


class LossFunction(Enum):
    l2 = "l2"
    smooth_l1 = "smooth_l1"
    l1 = "l1"


class TargetUpdate(Enum):
    soft = "soft"
    hard = "hard"


@dataclass
class LossConfig:
    """DQN loss, its value estimator and the target network update."""

    double_dqn: bool = True
    loss_function: LossFunction = LossFunction.l2
    gamma: float = 0.97
    n_steps: int = 5
    """n-step returns: the target sums ``n`` rewards and bootstraps with ``gamma ** n``."""
    target_update: TargetUpdate = TargetUpdate.soft
    tau: float = 0.02
    hard_update_interval: int = 1000
    fast: bool = True
    """The fused step (``fused_update.FusedUpdate``) where it applies, else
    ``TensorDQNLoss`` and ``ForeachSoftUpdate``: torchrl's numbers to float rounding,
    faster. ``false``: torchrl's ``DQNLoss`` and ``SoftUpdate`` with autograd and Adam."""


def _check_loss(loss: DictConfig) -> None:
    require(0 <= loss.gamma < 1, "loss.gamma", "in [0, 1)", loss.gamma)
    require(loss.n_steps >= 1, "loss.n_steps", ">= 1", loss.n_steps)
    require(0 < loss.tau <= 1, "loss.tau", "in (0, 1]", loss.tau)
    require(
        loss.hard_update_interval >= 1,
        "loss.hard_update_interval",
        ">= 1",
        loss.hard_update_interval,
    )


@dataclass
class OptimConfig:
    """Adam and the number of gradient updates per collected batch."""

    lr: float = 5e-3
    weight_decay: float = 0.0
    max_grad_norm: float | None = 10.0
    updates_per_batch: int = 32
    compile: bool = False
    """``torch.compile`` the loss (forward and backward); pays off in long runs."""
    lr_end: float | None = None
    """Decay ``lr`` linearly to this over ``lr_decay_frames`` (null: a constant ``lr``)."""
    lr_decay_frames: int | None = None
    """Frames of the decay (null: the run's whole budget, ``collector.total_frames``)."""
    ema: float | None = None
    """The policy that is evaluated, saved as ``best.pt``'s and exported: an exponential
    moving average of the online network's parameters, each gradient step mixing in this
    share of them (e.g. 0.001: about the last 1,000 steps); null: the online network."""


def scheduled_lr(optim: DictConfig, frames: int, budget: int) -> float:
    """The learning rate after ``frames`` collected frames: ``optim.lr`` decayed linearly
    to ``optim.lr_end`` over ``optim.lr_decay_frames`` (or the ``budget``), then held.

    A function of the frames alone, so a resumed run goes on along the same schedule
    with nothing more to checkpoint. (torch's ``LinearLR`` steps a factor per call and
    keeps that count as state; the frames are what a run already restores.)
    """
    if optim.lr_end is None:
        return float(optim.lr)
    span = optim.lr_decay_frames or budget
    done = min(max(frames, 0) / span, 1.0)
    return float(optim.lr + (optim.lr_end - optim.lr) * done)


def _check_optim(optim: DictConfig) -> None:
    require(optim.lr > 0 and math.isfinite(optim.lr), "optim.lr", "> 0", optim.lr)
    require(optim.weight_decay >= 0, "optim.weight_decay", ">= 0", optim.weight_decay)
    if optim.max_grad_norm is not None:
        require(optim.max_grad_norm > 0, "optim.max_grad_norm", "> 0 or null", optim.max_grad_norm)
    require(
        optim.updates_per_batch >= 1, "optim.updates_per_batch", ">= 1", optim.updates_per_batch
    )
    if optim.lr_end is not None:
        require(optim.lr_end > 0 and math.isfinite(optim.lr_end), "optim.lr_end", "> 0 or null",
                optim.lr_end)
    if optim.lr_decay_frames is not None:
        require(optim.lr_decay_frames >= 1, "optim.lr_decay_frames", ">= 1 or null",
                optim.lr_decay_frames)
    if optim.get("ema") is not None:
        require(0 < optim.ema <= 1, "optim.ema", "in (0, 1] or null", optim.ema)


def averaged_network(q_network: QValueActor, ema: float, steps_per_update: int) -> AveragedModel:
    """torch's ``AveragedModel`` of ``q_network``: an exponential moving average of its
    parameters, brought up to date once per ``steps_per_update`` gradient steps with the
    weight those steps give the newest parameters, ``1 - (1 - ema) ** steps_per_update``
    (its first update copies them). Its ``module`` is the averaged Q network."""
    from torch.optim.swa_utils import AveragedModel, get_ema_multi_avg_fn

    decay = (1.0 - ema) ** steps_per_update
    return AveragedModel(q_network, multi_avg_fn=get_ema_multi_avg_fn(decay), use_buffers=True)


def make_loss(loss_cfg: DictConfig, q_network: QValueActor) -> DQNLoss:
    """torchrl ``DQNLoss`` (optionally double DQN) with a TD(0) value estimator.

    With ``loss.n_steps`` > 1 the stored transitions are n-step ones (``n_step.py``):
    the estimator discounts each bootstrap by ``gamma ** steps_to_next_obs``.
    ``loss.fast`` (default) gives ``TensorDQNLoss``, the same loss computed on
    plain tensors, where it can run the Q network (Linear and parameter-free layers in
    sequence, LayerNorm included; ``DQNLoss`` otherwise, e.g. for ``network.dueling``).
    """
    from torchrl.objectives import DQNLoss

    from circle_agent.dqn.loss import TensorDQNLoss

    fast = loss_cfg.fast and TensorDQNLoss.unsupported(q_value_net(q_network)) is None
    loss_class = TensorDQNLoss if fast else DQNLoss
    loss = loss_class(
        value_network=q_network,
        loss_function=loss_cfg.loss_function.name,
        delay_value=True,
        double_dqn=loss_cfg.double_dqn,
        # A categorical spec: with the default one-hot handling the loss would
        # silently compute (q * action).sum(-1) on an index.
        action_space=action_spec(q_network.spec["action"].space.n),
    )
    loss.make_value_estimator(gamma=loss_cfg.gamma)
    return loss


def make_target_updater(loss_cfg: DictConfig, loss: DQNLoss) -> TargetNetUpdater:
    """``SoftUpdate`` (Polyak, ``tau`` per update) or ``HardUpdate`` (copy every N updates).

    With ``loss.fast`` the soft update is ``ForeachSoftUpdate`` (same arithmetic, one fused op).

    torchrl's ``HardUpdate`` copies when its counter reaches the interval and
    then restarts from 0, i.e. every ``interval + 1`` steps; it is given
    ``N - 1`` so that the copy happens every ``loss.hard_update_interval`` updates.
    """
    from torchrl.objectives import HardUpdate, SoftUpdate

    from circle_agent.dqn.soft_update import ForeachSoftUpdate

    if loss_cfg.target_update.name == "soft":
        soft_update = ForeachSoftUpdate if loss_cfg.fast else SoftUpdate
        return soft_update(loss, tau=loss_cfg.tau)
    return HardUpdate(loss, value_network_update_interval=loss_cfg.hard_update_interval - 1)


def make_optimizer(optim_cfg: DictConfig, loss: DQNLoss) -> torch.optim.Adam:
    """Adam over the loss's trainable parameters (the online Q network).

    ``fused=True``: one kernel for all parameters instead of the default per-tensor
    loop (the timing in BENCHMARKS.md).
    """
    return torch.optim.Adam(
        loss.parameters(), lr=optim_cfg.lr, weight_decay=optim_cfg.weight_decay, fused=True
    )


@dataclass
class Agent:
    """Everything the update step needs, built together from one config."""

    q_network: QValueActor
    loss: DQNLoss
    target_updater: TargetNetUpdater
    optimizer: torch.optim.Optimizer
    max_grad_norm: float | None = None
    loss_fn: Callable[[TensorDictBase], torch.Tensor] | None = None
    """The scalar loss of a batch; default: ``loss(batch)["loss"]``, eager."""
    lr_schedule: Callable[[int, int], float] | None = None
    """The learning rate after a number of collected frames of a budget (:func:`scheduled_lr`)."""
    fused: Callable[..., torch.Tensor] | None = None
    """The whole step written out (``fused_update.FusedUpdate``, ``loss.fast=true``);
    ``None``: autograd, ``clip_grad_norm_``, the optimizer and the target updater."""
    averaged: AveragedModel | None = None
    """The moving average of the online network (``optim.ema``), updated after each
    :meth:`learn`; ``None``: the online network is the policy."""

    @property
    def policy_network(self) -> QValueActor:
        """The Q network whose greedy policy is evaluated, saved and exported."""
        return self.q_network if self.averaged is None else self.averaged.module

    def follow_lr_schedule(self, frames: int, budget: int) -> float | None:
        """Set the optimiser's learning rate for ``frames`` collected frames of a run of
        ``budget`` frames and return it; ``None`` (nothing set) without a schedule."""
        if self.lr_schedule is None:
            return None
        lr = self.lr_schedule(frames, budget)
        for group in self.optimizer.param_groups:
            group["lr"] = lr
        return lr

    def learn(
        self,
        buffer: TensorDictReplayBuffer,
        count: int,
        on_non_finite: Callable[[str], None] | None = None,
    ) -> list[torch.Tensor]:
        """``count`` gradient steps on batches replayed from ``buffer``; their losses.

        A prioritized buffer gets each batch's new priorities before the next is
        drawn. With the fused step and uniform sampling, the ``count`` batches are
        drawn at once and stepped through together (``FusedUpdate.steps``).
        """
        from circle_agent.dqn.replay_buffer import replay_batches, replay_sample, update_priorities

        losses = None
        if self.fused is not None:
            samples = replay_sample(buffer, count)
            if samples is not None:
                losses = list(self.fused.steps(samples, count, on_non_finite))
        if losses is None:
            losses = []
            for batch in replay_batches(buffer, count):
                losses.append(self.update(batch, on_non_finite))
                update_priorities(buffer, batch)
        if self.averaged is not None:
            self.averaged.update_parameters(self.q_network)
        return losses

    def update(
        self, batch: TensorDictBase, on_non_finite: Callable[[str], None] | None = None
    ) -> torch.Tensor:
        """One gradient step on a sampled ``batch``; returns the (detached) loss.

        The loss writes each sample's TD error into ``batch["td_error"]``, which
        a prioritized buffer reads back as the new priorities. A NaN or
        infinite loss or gradient is never applied: ``on_non_finite(what)``
        is called instead (it is expected to raise).
        """
        if self.fused is not None:
            return self.fused(batch, on_non_finite)
        loss = self.loss_fn(batch) if self.loss_fn else self.loss(batch)["loss"]
        if on_non_finite is not None and not torch.isfinite(loss):
            on_non_finite("the loss")
        self.optimizer.zero_grad(set_to_none=True)
        loss.backward()
        norm = nn.utils.clip_grad_norm_(self.loss.parameters(), self.max_grad_norm or float("inf"))
        if on_non_finite is not None and not torch.isfinite(norm):
            self.optimizer.zero_grad(set_to_none=True)
            on_non_finite("a gradient")
        self.optimizer.step()
        self.target_updater.step()
        return loss.detach()


def compiled_loss(loss: DQNLoss) -> Callable[[TensorDictBase], torch.Tensor]:
    """``loss(batch)["loss"]`` through ``torch.compile`` (inductor, static shapes).

    Dynamo traces the tensordict bookkeeping of ``DQNLoss`` away, and
    AOTAutograd compiles the backward too (BENCHMARKS.md has the timings).
    The first call compiles, which takes seconds.
    """

    def scalar_loss(batch: TensorDictBase) -> torch.Tensor:
        return loss(batch)["loss"]

    return torch.compile(scalar_loss, dynamic=False)


def make_agent(loss_cfg: DictConfig, optim_cfg: DictConfig, q_network: QValueActor) -> Agent:
    """The agent that trains ``q_network``: loss, target updater, optimiser and its
    learning-rate schedule (``optim.lr_end``, over the run's budget); with ``loss.fast`` and
    without ``optim.compile``, the fused step over them where it applies."""
    from circle_agent.dqn.fused_update import FusedUpdate, unsupported

    loss = make_loss(loss_cfg, q_network)
    target_updater = make_target_updater(loss_cfg, loss)
    optimizer = make_optimizer(optim_cfg, loss)
    schedule = None
    if optim_cfg.lr_end is not None:
        schedule = functools.partial(scheduled_lr, optim_cfg)
    averaged = None
    if optim_cfg.get("ema") is not None:
        averaged = averaged_network(q_network, optim_cfg.ema, optim_cfg.updates_per_batch)
    loss_fn = compiled_loss(loss) if optim_cfg.compile else None
    fused = None
    if (loss_cfg.fast and not optim_cfg.compile
            and unsupported(loss, optimizer, target_updater) is None):
        fused = FusedUpdate(loss, optimizer, target_updater, optim_cfg.max_grad_norm)
    return Agent(
        q_network=q_network,
        loss=loss,
        target_updater=target_updater,
        optimizer=optimizer,
        max_grad_norm=optim_cfg.max_grad_norm,
        loss_fn=loss_fn,
        lr_schedule=schedule,
        fused=fused,
        averaged=averaged,
    )


LOSSES = OptionGroup("loss", {"dqn": Option(LossConfig, make_loss, _check_loss)}, tag=None)
OPTIMS = OptionGroup("optim", {"adam": Option(OptimConfig, make_optimizer, _check_optim)}, tag=None)
