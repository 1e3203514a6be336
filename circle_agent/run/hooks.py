"""Hooks: what a training run does besides the algorithm, called at named points of the loop.

The loop (:meth:`~circle_agent.run.trainer.Trainer.run`) is DQN's: collect a batch,
store it, take the gradient steps, copy the weights to the collector. At four points it
calls its :class:`Hooks` in order, each a :class:`Hook` with its own state:

* ``after_collect(state, data)``: a batch has been collected and counted;
* ``before_updates(state)``: the gradient steps of this batch are about to start;
* ``after_batch(state)``: the batch is stored, learned from and the weights synced;
* ``at_end(state)``: the loop is over and the last checkpoint is written;

``stop_requested(state)`` after every batch ends the loop when a hook says so, and
``close()`` releases what a hook holds (a child process, a logger, a terminal bar),
whether the run finished or failed. ``state`` is the run's
:class:`~circle_agent.run.progress.RunState`, the one thing the loop and its hooks share.

The hooks of a run, in the order they are called: the evaluations
(``run/evaluations.py``), the scalar log (``run/loggers.py``), the periodic checkpoints
(``run/checkpoint.py``), and the small ones here: the run's figures
(:class:`FigureHook`), the terminal bar (:class:`ProgressBar`), the stop on success
(:class:`StopOnSuccess`), the run's memory figures (:class:`RunMemory`) and,
before the updates, the learning-rate schedule (:class:`LearningRateSchedule`).

torchrl's ``torchrl.trainers.Trainer`` registers operations the same way, but owns the
loop, the optimiser step and the logging of each batch itself; the run here needs the
n-step storage, the forked evaluations and the checkpoints of ``torchrl.checkpoint``
between those steps, so the loop is the project's and only the idea is torchrl's.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import torch

from circle_agent.run.memory import process_peak_mb, resident_tree_mb, restart_peak

if TYPE_CHECKING:
    from collections.abc import Callable

    from tensordict import TensorDictBase

    from circle_agent.dqn.agent import Agent
    from circle_agent.reporting.run_figures import RunFigures
    from circle_agent.run.progress import RunState


class Hook:
    """One side concern of a run; every point does nothing unless a hook overrides it."""

    def after_collect(self, state: RunState, data: TensorDictBase) -> None:
        """A batch was collected; ``state.progress`` counts it already."""

    def before_updates(self, state: RunState) -> None:
        """The batch's gradient steps are next (not called before learning starts)."""

    def after_batch(self, state: RunState) -> None:
        """The batch is stored and learned from; the collector has the new weights."""

    def stop_requested(self, state: RunState) -> bool:
        """Whether the run should end after this batch."""
        return False

    def at_end(self, state: RunState) -> None:
        """The loop is over (budget, stop request or signal); the last checkpoint is written."""

    def close(self) -> None:
        """Release what the hook holds; called once, also when the run fails."""


class Hooks:
    """A run's hooks, called in order at each point."""

    def __init__(self, hooks: list[Hook]) -> None:
        self.hooks = list(hooks)

    def after_collect(self, state: RunState, data: TensorDictBase) -> None:
        for hook in self.hooks:
            hook.after_collect(state, data)

    def before_updates(self, state: RunState) -> None:
        for hook in self.hooks:
            hook.before_updates(state)

    def after_batch(self, state: RunState) -> None:
        for hook in self.hooks:
            hook.after_batch(state)

    def stop_requested(self, state: RunState) -> bool:
        return any(hook.stop_requested(state) for hook in self.hooks)

    def at_end(self, state: RunState) -> None:
        for hook in self.hooks:
            hook.at_end(state)

    def close(self) -> None:
        """Close every hook, in order, even if one of them raises (the first error wins)."""
        error: BaseException | None = None
        for hook in self.hooks:
            try:
                hook.close()
            except BaseException as raised:  # re-raised below
                error = error or raised
        if error is not None:
            raise error


class LearningRateSchedule(Hook):
    """``optim.lr_end``: the optimiser's learning rate for the frames so far, before each
    batch's updates (logged as ``train/lr``)."""

    def __init__(self, agent: Agent) -> None:
        self.agent = agent

    def before_updates(self, state: RunState) -> None:
        lr = self.agent.follow_lr_schedule(state.progress.frames, state.budget)
        if lr is not None:
            state.stats.add("train/lr", torch.tensor([lr]))


class FigureHook(Hook):
    """The report's figures of a run (``reporting/run_figures.py``): the episodes of each
    batch, the policy maps once every robot has finished k episodes, and at the end the
    returns, epsilon, trajectory, reward profile, final policy map and video; each picture
    goes to ``images`` (``{name: path}``), the video to ``video(name, path)``."""

    def __init__(
        self,
        figures: RunFigures,
        q_network: Any,
        epsilon: Callable[[], float],
        num_envs: int,
        images: Callable[[dict[str, Path]], None],
        video: Callable[[str, Path], None],
    ) -> None:
        self.figures, self.q_network, self.epsilon = figures, q_network, epsilon
        self.num_envs, self.images, self.video = max(num_envs, 1), images, video

    def after_collect(self, state: RunState, data: TensorDictBase) -> None:
        with state.times("storing"):
            self.figures.record(data, state.progress.frames, self.epsilon())

    def after_batch(self, state: RunState) -> None:
        with state.times("figures"):
            episodes_per_robot = state.progress.episodes // self.num_envs
            self.images(self.figures.policy_maps_due(self.q_network, episodes_per_robot))

    def at_end(self, state: RunState) -> None:
        self.images(self.figures.final(self.q_network, state.last_eval))
        if self.figures.video is not None:
            self.video("eval/rollout", self.figures.video)


class ProgressBar(Hook):
    """The run's bar on the terminal (tqdm): frames of the budget and tqdm's frames per
    second, with epsilon, the last logged mean episode return (``-`` before the first) and
    the last evaluation."""

    def __init__(self, budget: int, frames: int, enabled: bool, epsilon) -> None:
        from tqdm import tqdm

        self.epsilon = epsilon
        self._bar = tqdm(
            total=budget, initial=frames, disable=not enabled, unit="frame", dynamic_ncols=True
        )

    def after_batch(self, state: RunState) -> None:
        last, episode_return = state.last_eval, state.stats.last.get("train/episode_return")
        self._bar.update(state.batch_frames)  # the bar shows frames per second itself
        self._bar.set_postfix(
            eps=f"{self.epsilon():.2f}",
            ret="-" if episode_return is None else f"{episode_return:.1f}",
            eval="-" if last is None else last.metrics.label(),
            refresh=False,
        )

    def close(self) -> None:
        self._bar.close()


class StopOnSuccess(Hook):
    """``train.stop_when``: with anything but ``never``, the run ends at the batch where
    its last evaluation succeeded."""

    def __init__(self, enabled: bool) -> None:
        self.enabled = enabled

    def stop_requested(self, state: RunState) -> bool:
        return self.enabled and state.succeeded


class RunMemory(Hook):
    """The run's memory figures (``run/memory.py``): the collector's worker processes'
    peaks (``procs`` of torchrl's multi-process collectors), read after each batch and at
    the end, a worker's last reading kept once it has ended; at the end, the resident
    memory of this process and its children, shared pages once. With ``restart``, this
    process's own peak is restarted first (a multirun's later job)."""

    def __init__(self, collector: object, restart: bool = False) -> None:
        self.procs = list(getattr(collector, "procs", None) or [])
        self._peaks: dict[int, float] = {}  # VmHWM only grows while a process lives
        self.resident_mb: float | None = None
        """This process and its children at the run's end, shared pages once (MB)."""
        if restart:
            restart_peak()

    @property
    def worker_peak_mb(self) -> float | None:
        """The workers' summed peaks in MB; ``None`` without worker processes."""
        return sum(self._peaks.values()) if self._peaks else None

    def after_batch(self, state: RunState) -> None:
        self._read()

    def at_end(self, state: RunState) -> None:
        self._read()
        # The replay buffer at its fullest, the worker still running.
        self.resident_mb = resident_tree_mb()

    def _read(self) -> None:
        for proc in self.procs:
            peak = process_peak_mb(proc.pid)  # None once it has ended: the last reading holds
            if peak is not None:
                self._peaks[proc.pid] = peak
