"""Aggregate statistics over seeds with ``rliable`` (Agarwal et al., 2021).

Every estimate is rliable's: the interquartile mean (IQM, the mean of the
middle 50% of the seeds), percentile confidence intervals from its stratified
bootstrap (one task here, so the seeds of an arm are resampled), the
probability of improvement (a Mann-Whitney U statistic) and performance
profiles. Only the success rate's interval is not a bootstrap one: a bootstrap
of 10 successes out of 10 has no width, so it is the Wilson score interval
(statsmodels, which rliable brings along).

rliable (with pandas, seaborn, arch, statsmodels) is imported inside the
functions, so that importing this module stays cheap and no training process
pulls it in. rliable's bootstrap draws its indices from NumPy's global
generator (it ignores ``random_state``), so every estimate here runs under
:func:`_seeded`: the same scores give the same intervals, and the caller's
global state is put back.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass

import numpy as np

CONFIDENCE = 0.95
REPS = 2000
"""Bootstrap replications (rliable's own default for performance profiles)."""
SEED = 0


@dataclass(frozen=True)
class Estimate:
    """A point estimate and its 95% confidence interval."""

    value: float
    low: float
    high: float

    def as_dict(self) -> dict[str, float | list[float]]:
        return {"value": self.value, "ci95": [self.low, self.high]}


@contextmanager
def _seeded(seed: int) -> Iterator[None]:
    state = np.random.get_state()
    np.random.seed(seed)
    try:
        yield
    finally:
        np.random.set_state(state)


def _column(values: np.ndarray) -> np.ndarray:
    """Scores as rliable's ``(num_runs, num_tasks)`` matrix with one task."""
    values = np.asarray(values, dtype=float)
    if values.ndim != 1 or values.size == 0 or not np.isfinite(values).all():
        raise ValueError(f"expected a non-empty 1-D array of finite scores, got {values!r}")
    return values.reshape(-1, 1)


def _interval_estimates(
    scores: Mapping[str, np.ndarray | list[np.ndarray]],
    func: Callable[..., np.ndarray],
    reps: int,
    seed: int,
) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
    from rliable import library

    with _seeded(seed):
        return library.get_interval_estimates(
            scores, func, reps=reps, confidence_interval_size=CONFIDENCE
        )


def iqm(values: np.ndarray) -> float:
    """The interquartile mean of ``values`` (rliable's ``aggregate_iqm``)."""
    from rliable import metrics

    return float(metrics.aggregate_iqm(_column(values)))


def _iqm_per_column(scores: np.ndarray) -> np.ndarray:
    """rliable's ``aggregate_iqm`` (``scipy.stats.trim_mean(x, 0.25)``) of each column,
    in one vectorised call: the bootstrap calls it once per replication."""
    from scipy.stats import trim_mean

    return trim_mean(scores, 0.25, axis=0)


def iqm_estimates(
    columns: Mapping[str, np.ndarray], reps: int = REPS, seed: int = SEED
) -> dict[str, Estimate]:
    """IQM and 95% bootstrap CI of each named column of one arm's per-seed scores.

    The columns (same seeds) go through one bootstrap as rliable's tasks: the
    stratified bootstrap resamples each task's runs on their own, so each
    column's interval is the one it would get alone.
    """
    names = list(columns)
    matrix = np.hstack([_column(columns[name]) for name in names])
    points, intervals = _interval_estimates({"arm": matrix}, _iqm_per_column, reps, seed)
    return {
        name: Estimate(float(points["arm"][j]), *map(float, intervals["arm"][:, j]))
        for j, name in enumerate(names)
    }


def success_rate(successes: np.ndarray) -> Estimate:
    """Share of successful seeds with its 95% Wilson score interval."""
    from statsmodels.stats.proportion import proportion_confint

    successes = np.asarray(successes, dtype=bool)
    if successes.size == 0:
        raise ValueError("no seeds")
    count, n = int(successes.sum()), successes.size
    low, high = proportion_confint(count, n, alpha=1 - CONFIDENCE, method="wilson")
    return Estimate(count / n, float(low), float(high))


def probability_of_improvement(
    x: np.ndarray,
    y: np.ndarray,
    lower_is_better: bool = False,
    reps: int = REPS,
    seed: int = SEED,
) -> Estimate:
    """P(a random seed of X scores better than a random seed of Y), ties counted
    half, with a 95% CI from rliable's independent bootstrap of both samples."""
    from rliable import metrics

    sign = -1.0 if lower_is_better else 1.0
    pair = [sign * _column(x), sign * _column(y)]

    def improvement(scores_x: np.ndarray, scores_y: np.ndarray) -> np.ndarray:
        return np.array([metrics.probability_of_improvement(scores_x, scores_y)])

    points, intervals = _interval_estimates({"pair": pair}, improvement, reps, seed)
    return Estimate(float(points["pair"][0]), *map(float, intervals["pair"][:, 0]))


def performance_profiles(
    scores: Mapping[str, np.ndarray],
    taus: np.ndarray,
    lower_is_better: bool = False,
    reps: int = REPS,
    seed: int = SEED,
) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
    """Each arm's fraction of seeds scoring better than each ``tau`` (above it, or
    below it with ``lower_is_better``) and its ``(2, len(taus))`` 95% bands."""
    from rliable import library

    sign = -1.0 if lower_is_better else 1.0
    signed = {arm: sign * _column(values) for arm, values in scores.items()}
    with _seeded(seed):
        return library.create_performance_profile(
            signed, sign * np.asarray(taus, dtype=float), reps=reps,
            confidence_interval_size=CONFIDENCE,
        )


def iqm_curves(
    curves: Mapping[str, np.ndarray], reps: int = REPS, seed: int = SEED
) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
    """IQM over seeds at each point of a common grid, with ``(2, points)`` 95% bands;
    ``curves[arm]`` is ``(seeds, points)``."""
    shaped = {}
    for arm, values in curves.items():
        values = np.asarray(values, dtype=float)
        if values.ndim != 2 or not np.isfinite(values).all():
            raise ValueError(f"{arm}: expected a finite (seeds, points) array")
        shaped[arm] = values[:, None, :]
    return _interval_estimates(
        shaped, lambda scores: _iqm_per_column(scores[:, 0, :]), reps, seed
    )
