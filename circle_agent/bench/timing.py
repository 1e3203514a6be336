"""How the benchmark times its rows: medians of repeats, rows taking turns."""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable


def median_rate(run: Callable[[], int], repeats: int) -> float:
    """Median of ``count / seconds`` over ``repeats`` calls of ``run`` (returns the count)."""
    return median_timed_rate(timed(run), repeats)


def timed(run: Callable[[], int]) -> Callable[[], tuple[int, float]]:
    """``run`` (which returns a count) as one that returns ``(count, seconds)``."""

    def timed_run() -> tuple[int, float]:
        start = time.perf_counter()
        count = run()
        return count, time.perf_counter() - start

    return timed_run


def interleaved_rates(
    runs: dict[str, Callable[[], tuple[int, float]]], repeats: int
) -> dict[str, float]:
    """Median ``count / seconds`` of each run, the runs taking turns (one repeat
    of each, then the next round) as in :func:`interleaved_ms`: their ratios to
    row 1 then hold through a slow patch of the machine."""
    rates: dict[str, list[float]] = {name: [] for name in runs}
    for _ in range(repeats):
        for name, run in runs.items():
            count, seconds = run()
            rates[name].append(count / seconds)
    return {name: statistics.median(values) for name, values in rates.items()}


def median_timed_rate(run: Callable[[], tuple[int, float]], repeats: int) -> float:
    """Median rate where ``run`` times itself and returns ``(count, seconds)``."""
    return interleaved_rates({"run": run}, repeats)["run"]


def interleaved_ms(
    steps: dict[str, tuple[Callable[[], None], int, int]], repeats: int
) -> dict[str, float]:
    """Median ms per unit of work of each ``name: (step, calls, units per call)``.

    The steps take turns (one repeat of each, then the next round), so that a
    slow patch of this shared machine slows all of them alike and their
    ratios hold.
    """
    rounds = interleaved_ms_rounds(steps, repeats)
    return {name: statistics.median(values) for name, values in rounds.items()}


def interleaved_ms_rounds(
    steps: dict[str, tuple[Callable[[], None], int, int]],
    repeats: int,
    elsewhere: dict[str, Callable[[], float]] | None = None,
) -> dict[str, list[float]]:
    """Each round's ms per unit of work of every step, as in :func:`interleaved_ms`,
    and of each ``elsewhere`` step, one that times itself (e.g. in another process)
    and returns its ms per unit, taking its turn after the others in each round."""
    for step, _, per_call in steps.values():
        for _ in range(max(20 // per_call, 2)):
            step()
    elsewhere = elsewhere or {}
    times: dict[str, list[float]] = {name: [] for name in [*steps, *elsewhere]}
    for _ in range(repeats):
        for name, (step, calls, per_call) in steps.items():
            start = time.perf_counter()
            for _ in range(calls):
                step()
            times[name].append(1000.0 * (time.perf_counter() - start) / (calls * per_call))
        for name, timed_elsewhere in elsewhere.items():
            times[name].append(timed_elsewhere())
    return times
