"""What a training run keeps track of: its progress, running means, stop requests."""

from __future__ import annotations

import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any

import torch

from circle_agent.common.signals import CaughtStopSignals
from circle_agent.run.evaluation import EvaluationHistory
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


class ProgressBar:
    """The run's bar on the terminal (tqdm): frames of the budget, with frames per second,
    epsilon, the last episode return and the last evaluation."""

    def __init__(self, budget: int, frames: int, enabled: bool) -> None:
        from tqdm import tqdm

        self._bar = tqdm(
            total=budget, initial=frames, disable=not enabled, unit="frame", dynamic_ncols=True
        )

    def show(
        self, new_frames: int, fps: float, eps: float, last_return: float, evaluation: str
    ) -> None:
        self._bar.update(new_frames)
        self._bar.set_postfix(
            fps=f"{fps:.0f}",
            eps=f"{eps:.2f}",
            ret=f"{last_return:.1f}",
            eval=evaluation,
            refresh=False,
        )

    def close(self) -> None:
        self._bar.close()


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
