"""What a training run keeps track of: its progress, evaluation history, running means,
phase times and clock (:class:`RunState`, shared by the loop and its hooks), and its stop
requests."""

from __future__ import annotations

import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import asdict, dataclass, field
from typing import Any

import torch

from circle_agent.common.signals import CaughtStopSignals
from circle_agent.tasks.evaluation import Evaluation


@dataclass
class Progress:
    """Where a run stands; saved in every checkpoint and restored on resume."""

    frames: int = 0
    updates: int = 0
    episodes: int = 0
    evaluations: int = 0
    wall_time_s: float = 0.0
    first_success_frames: int | None = None
    first_success_wall_time_s: float | None = None
    first_success_episodes: float | None = None
    """Finished training episodes per env (robot) at the first success."""
    last_logged_frames: int = 0
    logger_run_id: str | None = None
    history: dict[str, Any] = field(default_factory=dict)

    def count_evaluation(
        self, success: bool, wall_time_s: float, num_envs: int, frames: int, episodes: int
    ) -> None:
        """One more evaluation, of the policy at ``frames`` and ``episodes``; the first
        success is noted there (a forked evaluation is counted frames later)."""
        self.evaluations += 1
        if success and self.first_success_frames is None:
            self.first_success_frames = frames
            self.first_success_wall_time_s = wall_time_s
            self.first_success_episodes = episodes / max(num_envs, 1)


@dataclass
class EvaluationHistory:
    """Evaluations of one run: the best so far and how reliably it keeps succeeding.

    Greedy DQN policies flicker; ``success_rate`` is the share of evaluations,
    from the first successful one on, that succeed (for the TurtleBot: the
    ``circling_rate``).
    """

    count: int = 0
    first_success: int | None = None
    """Index of the first successful evaluation."""
    successes_since_first: int = 0
    best_key: tuple[bool, float] | None = None

    def add(self, evaluation: Evaluation) -> bool:
        """Record an evaluation; ``True`` if it is the best so far."""
        if evaluation.success and self.first_success is None:
            self.first_success = self.count
        if self.first_success is not None and evaluation.success:
            self.successes_since_first += 1
        self.count += 1
        # Success beats failure; then the task's score (e.g. lower radius error) wins.
        key = (evaluation.success, evaluation.metrics.score)
        is_best = self.best_key is None or key > self.best_key
        if is_best:
            self.best_key = key
        return is_best

    @property
    def success_rate(self) -> float:
        if self.first_success is None:
            return 0.0
        return self.successes_since_first / (self.count - self.first_success)

    def state_dict(self) -> dict:
        return {
            "count": self.count,
            "first_success": self.first_success,
            "successes_since_first": self.successes_since_first,
            "best_key": None if self.best_key is None else list(self.best_key),
        }

    def load_state_dict(self, state: dict) -> None:
        self.count = state.get("count", 0)
        self.first_success = state.get("first_success")
        self.successes_since_first = state.get("successes_since_first", 0)
        best = state.get("best_key")
        self.best_key = None if best is None else (bool(best[0]), float(best[1]))


class TrainingStats:
    """Running means of the training scalars between two log lines."""

    def __init__(self) -> None:
        self._sums: dict[str, float] = {}
        self._counts: dict[str, int] = {}
        self.last: dict[str, float] = {}

    def add(self, name: str, values: torch.Tensor) -> None:
        values = values.detach().float().reshape(-1)
        if values.numel():
            self._sums[name] = self._sums.get(name, 0.0) + float(values.sum())
            self._counts[name] = self._counts.get(name, 0) + values.numel()

    def pop_means(self) -> dict[str, float]:
        means = {name: total / self._counts[name] for name, total in self._sums.items()}
        self.last.update(means)
        self._sums.clear()
        self._counts.clear()
        return means


class PhaseTimes:
    """Wall seconds a run spends in each part of its loop, summed over the run
    (``summary.json``'s ``time_split_s``)."""

    def __init__(self) -> None:
        self.seconds: dict[str, float] = {}

    def add(self, phase: str, seconds: float) -> None:
        self.seconds[phase] = self.seconds.get(phase, 0.0) + seconds

    @contextmanager
    def __call__(self, phase: str) -> Iterator[None]:
        """Count the time inside the ``with`` block to ``phase``."""
        started = time.perf_counter()
        try:
            yield
        finally:
            self.add(phase, time.perf_counter() - started)


def eval_metrics(evaluation: Evaluation, history: EvaluationHistory) -> dict[str, float]:
    """Scalars of an evaluation, with the success rate as ``eval/<success>_rate``
    (``eval/circling_rate`` for the TurtleBot)."""
    metrics = {f"eval/{key}": float(value) for key, value in evaluation.as_dict().items()}
    metrics[f"eval/{evaluation.metrics.SUCCESS}_rate"] = history.success_rate
    return metrics


class StopRequest(CaughtStopSignals):
    """SIGINT/SIGTERM handlers that ask the loop to stop after the current batch."""


@dataclass
class RunState:
    """What the training loop shares with its hooks: where the run stands, its history of
    evaluations, its running means, phase times and clock.

    ``saved`` is the dict the checkpoint's ``progress`` component holds: :meth:`sync`
    copies the progress (with the history) into it before every save.
    """

    progress: Progress
    history: EvaluationHistory
    budget: int
    """Frames the run ends at (``collector.total_frames`` in whole batches)."""
    num_envs: int
    saved: dict[str, Any]
    started: float
    """``time.perf_counter()`` at the run's frame 0 (a resumed run's clock goes on)."""
    stats: TrainingStats = field(default_factory=TrainingStats)
    times: PhaseTimes = field(default_factory=PhaseTimes)
    last_eval: Evaluation | None = None
    held_out: dict[str, dict[str, Any]] = field(default_factory=dict)
    batch_frames: int = 0
    """Frames of the batch the loop is at."""

    @property
    def succeeded(self) -> bool:
        """Whether the last evaluation counted succeeded (``False`` before the first)."""
        return self.last_eval is not None and self.last_eval.success

    @property
    def final(self) -> bool:
        """Whether this batch is the budget's last."""
        return self.progress.frames >= self.budget

    def elapsed_s(self) -> float:
        return time.perf_counter() - self.started

    def sync(self) -> None:
        """The progress, its wall clock and the history into ``saved`` (before a save)."""
        self.progress.wall_time_s = self.elapsed_s()
        self.progress.history = self.history.state_dict()
        self.saved.clear()
        self.saved.update(asdict(self.progress))

    def count(self, evaluation: Evaluation, wall_time_s: float, frames: int, episodes: int) -> bool:
        """An evaluation of the policy at ``frames`` and ``episodes``, in the progress and
        the history; ``True`` if it is the best so far."""
        self.progress.count_evaluation(
            evaluation.success, wall_time_s, self.num_envs, frames, episodes
        )
        self.last_eval = evaluation
        return self.history.add(evaluation)


def next_multiple(frames: int, interval: int) -> int:
    """The first multiple of ``interval`` above ``frames``."""
    return (frames // interval + 1) * interval
