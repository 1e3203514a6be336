"""``summary.json``: what a finished (or stopped) training run reports.

Frames, updates, episodes and the first success from the run's progress (in
the task's words: ``first_circling_frames`` for the TurtleBot), the final and
held-out evaluations (``held_out_circling`` counts the goals inside the training
range, ``held_out_outside_circling`` those outside it), and this process's start-up,
time split and memory.
"""

from __future__ import annotations

from dataclasses import asdict
from pathlib import Path
from typing import Any

from circle_agent.run.memory import peak_rss_mb
from circle_agent.run.progress import EvaluationHistory, PhaseTimes, Progress
from circle_agent.tasks.base import inside_training_range
from circle_agent.tasks.evaluation import Evaluation

SUMMARY_JSON = "summary.json"

_NOT_REPORTED = {"history", "last_logged_frames", "logger_run_id"}
"""Progress fields kept for resuming only."""


def run_summary(
    progress: Progress,
    history: EvaluationHistory,
    last: Evaluation | None,
    held_out: dict[str, dict[str, Any]],
    *,
    startup_s: float,
    times: PhaseTimes,
    first_batch_s: float | None,
    process_at_start_s: float | None = None,
    resumed_from: Path | None,
    resident_mb: float | None,
    worker_peak_mb: float | None,
    evaluation_peak_mb: float | None,
) -> dict[str, Any]:
    """The summary of a run whose last evaluation is ``last``. ``times`` and the memory
    figures are this process's (a resumed run's earlier processes are not in them)."""
    word = last.metrics.SUCCESS if last else "success"
    summary = {
        key.replace("success", word): value
        for key, value in asdict(progress).items()
        if key not in _NOT_REPORTED
    }
    summary[f"{word}_rate"] = history.success_rate
    summary["final_eval"] = last.as_dict() if last else None
    summary["final_score"] = last.metrics.score if last else None
    if held_out:
        summary["held_out"] = held_out
        won = {name: bool(m.get(word)) for name, m in held_out.items()}
        summary[f"held_out_{word}"] = sum(w for n, w in won.items() if inside_training_range(n))
        if not all(map(inside_training_range, won)):  # goals outside the range, apart
            summary[f"held_out_outside_{word}"] = sum(
                w for n, w in won.items() if not inside_training_range(n)
            )
    summary["startup_s"] = startup_s
    summary["time_split_s"] = {"startup": startup_s, **times.seconds}
    summary["process_to_first_batch_s"] = first_batch_s
    # Process age when the run's clock (wall_time_s) started; null for a sweep's later
    # runs. With it, a run's seconds from its process's start to an evaluation.
    summary["process_at_start_s"] = process_at_start_s
    summary["resumed_from"] = None if resumed_from is None else str(resumed_from)
    # Each process's own peak (run/memory.py): null where there was no such process.
    summary["peak_rss_mb"] = trainer_mb = peak_rss_mb()
    summary["peak_rss_worker_mb"] = worker_peak_mb  # the collector's worker processes
    summary["peak_rss_total_mb"] = trainer_mb + (worker_peak_mb or 0.0)  # the two together
    summary["peak_rss_evaluation_mb"] = evaluation_peak_mb  # the largest forked evaluation
    summary["resident_total_mb"] = resident_mb  # the same processes, shared pages once
    return summary
