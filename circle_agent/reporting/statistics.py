"""Aggregate statistics over seeds with ``rliable`` (Agarwal et al., 2021).

Every estimate is rliable's: the interquartile mean (IQM: the 25% trimmed mean, the mean
of the middle 50% of the seeds), percentile bootstrap confidence intervals (rliable's
stratified bootstrap, which with one task resamples the seeds of an arm), the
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
REPS = 10_000
"""Bootstrap replications of every interval."""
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


def iqm_per_column(scores: np.ndarray) -> np.ndarray:
    """rliable's ``aggregate_iqm`` of each column: the mean of the sorted values with
    ``int(n / 4)`` cut from each end (``scipy.stats.trim_mean(x, 0.25)``).

    Counted here with one sort, for the bootstrap's inner loop, where scipy's
    ``trim_mean``'s argument handling dominates (BENCHMARKS.md, "Timings the code's
    docstrings quoted"); the test suite checks that both agree. Point estimates are rliable's own.
    """
    n = scores.shape[0]
    cut = int(0.25 * n)
    return np.sort(scores, axis=0)[cut : n - cut].mean(axis=0)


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
    _, intervals = _interval_estimates({"arm": matrix}, iqm_per_column, reps, seed)
    return {
        name: Estimate(iqm(columns[name]), *map(float, intervals["arm"][:, j]))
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
    return improvement_estimates({"s": x}, {"s": y}, lower_is_better, reps, seed)["s"]


def improvement_estimates(
    x: Mapping[str, np.ndarray],
    y: Mapping[str, np.ndarray],
    lower_is_better: bool = False,
    reps: int = REPS,
    seed: int = SEED,
) -> dict[str, Estimate]:
    """:func:`probability_of_improvement` of each named column of X over Y's, in one
    bootstrap (rliable resamples each column's runs on their own).

    Point estimates are rliable's ``probability_of_improvement``. Inside the
    bootstrap the same statistic (the Mann-Whitney U over ``len(x) * len(y)``)
    is counted over all pairs at once, where rliable calls scipy's ``mannwhitneyu``
    once per replication (BENCHMARKS.md, "Timings the code's docstrings quoted"); the
    test suite checks that both agree.
    """
    from rliable import metrics

    sign = -1.0 if lower_is_better else 1.0
    names = list(x)
    pair = [sign * np.hstack([_column(x[name]) for name in names]),
            sign * np.hstack([_column(y[name]) for name in names])]
    _, intervals = _interval_estimates({"pair": pair}, pairwise_improvement, reps, seed)
    return {
        name: Estimate(
            float(metrics.probability_of_improvement(pair[0][:, [j]], pair[1][:, [j]])),
            *map(float, intervals["pair"][:, j]),
        )
        for j, name in enumerate(names)
    }


def pairwise_improvement(scores_x: np.ndarray, scores_y: np.ndarray) -> np.ndarray:
    """Per column, P(X > Y) + P(X = Y) / 2 over all pairs of ``(runs, columns)`` scores."""
    x, y = scores_x[:, None, :], scores_y[None, :, :]
    return np.mean(x > y, axis=(0, 1)) + 0.5 * np.mean(x == y, axis=(0, 1))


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
            confidence_interval_size=CONFIDENCE, custom_profile_func=score_distribution,
        )


def score_distribution(scores: np.ndarray, taus: np.ndarray) -> np.ndarray:
    """rliable's ``score_distributions`` (the fraction of runs scoring above each tau) in
    one comparison: rliable's loops over the taus with ``np.vectorize``, about 90% of a
    study's figure time; the test suite checks that both agree."""
    return (scores.reshape(-1)[:, None] > np.asarray(taus)[None, :]).mean(axis=0)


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
    return _interval_estimates(shaped, lambda scores: iqm_per_column(scores[:, 0, :]), reps, seed)
