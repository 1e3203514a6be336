"""The study statistics (rliable) on data whose answer is known."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from circle_agent.reporting import statistics
from circle_agent.study.results import arm_scores, censored


def test_iqm_is_the_mean_of_the_middle_half():
    assert statistics.iqm(np.arange(1, 9)) == pytest.approx(4.5)  # mean of 3, 4, 5, 6
    assert statistics.iqm(np.array([1, 2, 3, 4, 100, 200, -50, -60])) == pytest.approx(2.5)


def _width(estimate: statistics.Estimate) -> float:
    return estimate.high - estimate.low


def test_iqm_interval_holds_the_true_value_and_shrinks_with_seeds():
    rng = np.random.default_rng(3)
    # A normal sample's IQM estimates its mean (the distribution is symmetric): 5.
    small = statistics.iqm_estimates({"x": rng.normal(5.0, 1.0, 25)}, reps=1000)["x"]
    large = statistics.iqm_estimates({"x": rng.normal(5.0, 1.0, 400)}, reps=1000)["x"]
    assert large.low < 5.0 < large.high
    assert small.low <= small.value <= small.high
    assert _width(large) < _width(small) / 2.5  # about sqrt(400 / 25) = 4 times narrower


def test_columns_get_their_own_iqm_and_reproducible_intervals():
    state = np.random.get_state()
    columns = {"a": np.arange(1.0, 9.0), "b": 10 * np.arange(1.0, 9.0)}
    first = statistics.iqm_estimates(columns, reps=300)
    assert first["a"].value == pytest.approx(4.5)
    assert first["b"].value == pytest.approx(45.0)
    assert first == statistics.iqm_estimates(columns, reps=300)
    assert np.array_equal(np.random.get_state()[1], state[1])  # the caller's generator is kept


def test_probability_of_improvement_of_dominating_and_identical_arms():
    better, worse = np.arange(10.0, 20.0), np.arange(0.0, 10.0)
    always = statistics.probability_of_improvement(better, worse, reps=300)
    assert (always.value, always.low, always.high) == (1.0, 1.0, 1.0)
    never = statistics.probability_of_improvement(better, worse, lower_is_better=True, reps=300)
    assert never.value == 0.0
    same = statistics.probability_of_improvement(worse, worse.copy(), reps=300)
    assert same.value == 0.5 and same.low < 0.5 < same.high
    rng = np.random.default_rng(0)
    alike = statistics.probability_of_improvement(
        rng.normal(size=200), rng.normal(size=200), reps=300
    )
    assert abs(alike.value - 0.5) < 0.08 and alike.low < 0.5 < alike.high


def test_probability_of_improvement_counts_ties_half():
    # x = [1, 3] against y = [1, 2]: of the 4 pairs, 3 > 1 and 3 > 2 win, 1 = 1 ties:
    # (2 + 1 / 2) / 4. x = [1, 2] against y = [2, 2]: no win, 2 ties: 1 / 4.
    assert statistics.probability_of_improvement(
        np.array([1.0, 3.0]), np.array([1.0, 2.0]), reps=50
    ).value == pytest.approx(0.625)
    assert statistics.probability_of_improvement(
        np.array([1.0, 2.0]), np.array([2.0, 2.0]), reps=50
    ).value == pytest.approx(0.25)


def test_vectorised_iqm_is_rliables_aggregate_iqm():
    from rliable import metrics

    rng = np.random.default_rng(2)
    for n in (1, 2, 3, 4, 7, 10, 33):
        scores = rng.normal(size=(n, 3))
        expected = [metrics.aggregate_iqm(scores[:, j]) for j in range(3)]
        assert statistics.iqm_per_column(scores) == pytest.approx(expected)


def test_vectorised_profile_is_rliables_score_distribution():
    from rliable import library

    scores = np.random.default_rng(4).integers(0, 6, (12, 1)).astype(float)  # ties with taus
    taus = np.linspace(-1, 7, 17)
    expected = library.score_distributions(scores, taus)
    assert statistics.score_distribution(scores, taus) == pytest.approx(expected)


def test_vectorised_improvement_is_rliables_statistic():
    from rliable import metrics

    rng = np.random.default_rng(1)
    for n, m in [(10, 10), (5, 10), (7, 3)]:
        x = rng.integers(0, 5, (n, 1)).astype(float)  # many ties
        y = rng.integers(0, 5, (m, 1)).astype(float)
        expected = metrics.probability_of_improvement(x, y)
        assert statistics.pairwise_improvement(x, y)[0] == pytest.approx(expected)
    x, y = rng.normal(size=(6, 2)), rng.normal(size=(4, 2))
    both = statistics.improvement_estimates({"a": x[:, 0], "b": x[:, 1]},
                                            {"a": y[:, 0], "b": y[:, 1]}, reps=100)
    for j, name in enumerate(("a", "b")):
        assert both[name].value == pytest.approx(
            metrics.probability_of_improvement(x[:, [j]], y[:, [j]])
        )
        assert both[name].low <= both[name].value <= both[name].high


def _wilson(k: int, n: int, z: float = 1.959964) -> tuple[float, float]:
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z / (1 + z * z / n) * np.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    return centre - half, centre + half


@pytest.mark.parametrize("k, n", [(10, 10), (5, 10), (0, 5), (3, 7)])
def test_success_rate_is_the_share_with_its_wilson_interval(k, n):
    estimate = statistics.success_rate(np.array([True] * k + [False] * (n - k)))
    assert estimate.value == pytest.approx(k / n)
    assert (estimate.low, estimate.high) == pytest.approx(_wilson(k, n), abs=1e-6)
    assert estimate.low < estimate.high  # 10 of 10 still has an interval


def test_performance_profile_is_the_fraction_below_each_threshold():
    errors = {"a": np.array([0.1, 0.2, 0.3, 0.4]), "b": np.array([1.0, 1.0, 2.0, 2.0])}
    taus = np.array([0.0, 0.25, 0.5, 1.5, 3.0])
    profiles, bands = statistics.performance_profiles(errors, taus, lower_is_better=True, reps=200)
    assert profiles["a"] == pytest.approx([0.0, 0.5, 1.0, 1.0, 1.0])
    assert profiles["b"] == pytest.approx([0.0, 0.0, 0.0, 0.5, 1.0])
    assert bands["a"].shape == (2, 5)
    assert (bands["a"][0] <= profiles["a"]).all() and (profiles["a"] <= bands["a"][1]).all()


def test_iqm_curves_give_the_iqm_at_each_point():
    seeds = np.arange(1.0, 9.0)[:, None]
    curves = {"arm": seeds * np.array([1.0, 2.0, 10.0])}  # IQMs 4.5, 9, 45
    points, bands = statistics.iqm_curves(curves, reps=200)
    assert points["arm"] == pytest.approx([4.5, 9.0, 45.0])
    assert bands["arm"].shape == (2, 3)
    assert (bands["arm"][0] <= points["arm"]).all() and (points["arm"] <= bands["arm"][1]).all()


def _rows(frames: list[int | None], budget: int = 100) -> list[dict]:
    return [
        {
            "circled": f is not None, "frames_to_circling": f, "budget_frames": budget,
            "wall_s_to_circling": None if f is None else f / 10, "wall_s": budget / 10,
            "episodes_to_circling": None if f is None else f / 50, "episodes": budget / 50,
            "final_radius_error": 0.1, "final_center_offset": 0.2,
        }
        for f in frames
    ]


def test_a_failed_seed_counts_at_the_budget_and_changes_the_iqm():
    rows = _rows([1, 2, 3, 4, 5, 6, 7, None])
    assert censored(rows, "frames_to_circling").tolist() == [1, 2, 3, 4, 5, 6, 7, 100]
    assert censored(rows, "wall_s_to_circling")[-1] == 10.0
    assert censored(rows, "episodes_to_circling")[-1] == 2.0
    kept = statistics.iqm(arm_scores(rows)["frames_to_circling"])
    dropped = statistics.iqm(np.arange(1.0, 8.0))
    assert kept == pytest.approx(4.5)  # 3, 4, 5, 6
    assert dropped == pytest.approx(4.0)  # 2, 3, 4, 5, 6: what dropping the failure would say


def test_bad_scores_are_refused():
    with pytest.raises(ValueError, match="finite"):
        statistics.iqm(np.array([1.0, np.nan]))
    with pytest.raises(ValueError, match="no seeds"):
        statistics.success_rate(np.array([], dtype=bool))


def test_training_and_study_modules_do_not_import_rliable():
    code = (
        "import sys, circle_agent.train, circle_agent.study.runner, circle_agent.study.results, "
        "circle_agent.reporting.statistics; "
        "heavy = ('rliable', 'arch', 'seaborn', 'statsmodels'); "
        "print(sorted(m for m in heavy if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
