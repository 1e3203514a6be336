"""A study's ``summary.json`` as rows of text cells: the tables that docs/results.md's
``python -m circle_agent.study.markdown`` and the dashboard's study section render.

The main table has one row per arm: its own overrides (those every arm has
left out), seeds, circling seeds with their Wilson interval, the IQM [95% CI]
of frames and episodes per robot to the first circling evaluation (censored
seeds counted), of the final radius error and of the centre offset, the
radius error over the oracle's, and the probability that a seed of the arm
circles in fewer frames than a seed of the reference arm. The held-out table
has one row per arm evaluated on ``goal.held_out``: the seeds whose final
policy circles each goal and all goals but one, and the held-out radius error.

``code`` formats names and overrides (Markdown: in backticks; HTML: as given).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

ORACLE_RADIUS_ERROR = 0.00138
"""m: ``python -m circle_agent.evaluate policy=oracle`` on the default config (docs/results.md)."""

Row = dict[str, str]


def _plain(text: str) -> str:
    return text


def interval(entry: dict[str, Any] | None, digits: str) -> str:
    """``IQM [low, high]`` of a metric's summary entry; ``-`` where it has none."""
    if not entry:
        return "-"
    low, high = entry["ci95"]
    return f"{entry['iqm']:{digits}} [{low:{digits}}, {high:{digits}}]"


def rate(entry: dict[str, Any], n: int) -> str:
    """``successes/n [low, high]`` of a success-rate entry."""
    low, high = entry["ci95"]
    return f"{entry['successes']}/{n} [{low:.2f}, {high:.2f}]"


def _all_censored(entry: dict[str, Any] | None) -> bool:
    """Whether every seed of a time-to-event entry is censored."""
    return bool(entry) and entry.get("censored") is not None and entry["censored"] == entry.get("n")


def _frames(entry: dict[str, Any] | None) -> str:
    """IQM [CI] of a time-to-event metric with its censored seeds; ``n/a`` where every
    seed is censored (the budget is then all the cell would say)."""
    censored = (entry or {}).get("censored")
    if _all_censored(entry):
        return f"n/a ({censored} censored)"
    text = interval(entry, ",.0f")
    return f"{text} ({censored} censored)" if censored else text


def _probability(entry: dict[str, Any], all_ties: bool = False) -> str:
    """P [CI]; ``n/a`` where every pair of seeds ties (both arms censored throughout)."""
    if all_ties:
        return "n/a (all ties)"
    low, high = entry["ci95"]
    return f"{entry['value']:.2f} [{low:.2f}, {high:.2f}]"


def _times_oracle(entry: dict[str, Any] | None, oracle: float) -> str:
    return f"{entry['iqm'] / oracle:.0f}" if entry else "-"


def summary_rows(
    summary: dict[str, Any],
    oracle: float = ORACLE_RADIUS_ERROR,
    code: Callable[[str], str] = _plain,
) -> list[Row]:
    """The main table: one row per arm, in the study's order."""
    arms, reference = summary["arms"], summary["reference"]
    improvement = (summary.get("probability_of_improvement") or {}).get("frames_to_circling", {})
    shared = set.intersection(*(set(arm["overrides"]) for arm in arms.values()))
    versus = f"P(fewer frames than {code(reference)})"
    reference_censored = _all_censored(
        (arms.get(reference) or {}).get("metrics", {}).get("frames_to_circling")
    )
    rows = []
    for name, arm in arms.items():
        own = " ".join(code(o) for o in arm["overrides"] if o not in shared) or "-"
        row = {"arm": code(name), "overrides": own, "seeds": str(arm["n"])}
        if not arm["n"]:
            rows.append({**row, "circled": "not run yet"})
            continue
        metrics, p = arm["metrics"], improvement.get(name)
        row["circled"] = rate(arm["success_rate"], arm["n"])
        row["frames to circling"] = _frames(metrics.get("frames_to_circling"))
        row["episodes per robot"] = interval(metrics.get("episodes_to_circling"), ".1f")
        row["final radius error (m)"] = interval(metrics.get("final_radius_error"), ".3f")
        row["x oracle"] = _times_oracle(metrics.get("final_radius_error"), oracle)
        row["centre offset (m)"] = interval(metrics.get("final_center_offset"), ".2f")
        all_ties = reference_censored and _all_censored(metrics.get("frames_to_circling"))
        row[versus] = "-" if p is None else _probability(p, all_ties)
        rows.append(row)
    return rows


def held_out_rows(summary: dict[str, Any], code: Callable[[str], str] = _plain) -> list[Row]:
    """The held-out table: one row per arm evaluated on held-out goals (none: ``[]``)."""
    rows = []
    for name, arm in summary["arms"].items():
        held_out = arm.get("held_out")
        if not held_out:
            continue
        n, goals = arm["n"], held_out["goals"]
        row = {"arm": code(name), "seeds": str(n)}
        row.update({f"circles {code(goal)}": rate(entry, n) for goal, entry in goals.items()})
        inside = held_out.get("inside", len(goals))  # goals inside the training range
        if inside:  # a fixed task's held-out circles all lie outside it
            row[f"circles {inside - 1}+ of {inside} inside"] = rate(held_out["all_but_one"], n)
        row["held-out radius error (m)"] = interval(held_out["radius_error"], ".3f")
        rows.append(row)
    return rows


def convergence_rows(
    summary: dict[str, Any],
    oracle: float = ORACLE_RADIUS_ERROR,
    code: Callable[[str], str] = _plain,
) -> list[Row]:
    """The convergence table: one row per arm whose seeds all ran their whole budget
    (``frames_to_precise`` in its metrics; none: ``[]``). The final columns are the last
    evaluation's, at the budget; the best ones the run's best evaluation's."""
    rows = []
    for name, arm in summary["arms"].items():
        metrics = arm.get("metrics") or {}
        precise = metrics.get("frames_to_precise")
        if precise is None:
            continue
        final = metrics.get("final_radius_error")
        after = metrics.get("circling_rate_after_first")
        threshold = precise["precise_max_radius_error"]
        rows.append({
            "arm": code(name),
            "seeds": str(arm["n"]),
            "final radius error (m)": interval(final, ".4f"),
            "x oracle": _times_oracle(final, oracle),
            "final centre offset (m)": interval(metrics.get("final_center_offset"), ".3f"),
            "best radius error (m)": interval(metrics.get("best_radius_error"), ".4f"),
            "circling after the first (IQM, min)": (
                "-" if after is None else f"{interval(after, '.2f')}, {after['min']:.2f}"
            ),
            f"frames to a {threshold:g} m circle": _frames(precise),
        })
    return rows


def columns(rows: list[Row]) -> list[str]:
    """Every column of ``rows`` in first-seen order (an arm not run yet has fewer)."""
    return list(dict.fromkeys(key for row in rows for key in row))
