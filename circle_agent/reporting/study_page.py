"""The study section of the dashboard: a study dir's ``summary.json`` as a table.

``python -m circle_agent.study`` writes ``results.csv``, ``summary.json``
(IQM and 95% CIs per arm and metric, success rates, probabilities of
improvement) and ``figures/``; ``python -m circle_agent.report STUDY_DIR``
shows them with this section above the usual per-job report.
"""

from __future__ import annotations

import html
import json
import shutil
from pathlib import Path

RESULTS_CSV = "results.csv"
SUMMARY_JSON = "summary.json"
METRICS = {
    "frames_to_circling": "frames to circling",
    "episodes_to_circling": "episodes per robot",
    "final_radius_error": "final radius error (m)",
    "final_center_offset": "final centre offset (m)",
}


def is_study_dir(path: Path) -> bool:
    """Whether ``path`` holds a study's outputs (a run dir has no ``results.csv``)."""
    return (path / RESULTS_CSV).is_file() and (path / SUMMARY_JSON).is_file()


def _interval(entry: dict | None, key: str = "iqm") -> str:
    if not entry:
        return "-"
    low, high = entry["ci95"]
    return f"{entry[key]:.3g} [{low:.3g}, {high:.3g}]"


def _rate(entry: dict, n: int) -> str:
    """A success rate of ``n`` seeds: successes/n, the rate and its interval."""
    return f"{entry['successes']}/{n} " + _interval(entry, "value")


def study_rows(summary: dict) -> list[dict[str, str]]:
    """One row per arm: success rate and the IQM [95% CI] of each metric."""
    improvement = (summary.get("probability_of_improvement") or {}).get("frames_to_circling", {})
    rows = []
    for name, arm in summary["arms"].items():
        rate = arm["success_rate"]
        row = {
            "arm": name,
            "overrides": " ".join(arm["overrides"]),
            "seeds": str(arm["n"]),
            "circled": _rate(rate, arm["n"]),
        }
        for key, label in METRICS.items():
            row[f"IQM {label}"] = _interval(arm["metrics"].get(key))
        versus = improvement.get(name)
        row[f"P(fewer frames than {summary.get('reference')})"] = (
            _interval(versus, "value") if isinstance(versus, dict) else "-"
        )
        rows.append(row)
    return rows


def held_out_rows(summary: dict) -> list[dict[str, str]]:
    """One row per arm evaluated on held-out goals: the seeds whose final policy circles
    each goal and all but one of them, and the IQM [95% CI] of the held-out radius error."""
    rows = []
    for name, arm in summary["arms"].items():
        held_out = arm.get("held_out")
        if not held_out:
            continue
        n, goals = arm["n"], held_out["goals"]
        row = {"arm": name, "seeds": str(n)}
        row.update({f"circles {goal}": _rate(entry, n) for goal, entry in goals.items()})
        row[f"circles {len(goals) - 1}+ of {len(goals)}"] = _rate(held_out["all_but_one"], n)
        row["IQM held-out radius error (m)"] = _interval(held_out["radius_error"])
        rows.append(row)
    return rows


def _html_table(rows: list[dict[str, str]], table_id: str) -> str:
    columns = list(rows[0]) if rows else ["arm"]
    head = "".join(f"<th>{html.escape(c)}</th>" for c in columns)
    body = "".join(
        "<tr>" + "".join(f"<td>{html.escape(row[c])}</td>" for c in columns) + "</tr>"
        for row in rows
    )
    return f'<table id="{table_id}"><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>'


def study_section(path: Path, out: Path) -> str:
    """HTML of the study in ``path`` (its figures copied into ``out``); ``""`` if none.

    A damaged ``summary.json`` gives a line naming it instead of the table."""
    if not is_study_dir(path):
        return ""
    try:
        summary = json.loads((path / SUMMARY_JSON).read_text())
        rows, held_out = study_rows(summary), held_out_rows(summary)
    except (OSError, ValueError, KeyError, TypeError) as error:
        return (
            f"<p>study summary {html.escape(str(path / SUMMARY_JSON))} unreadable: "
            f"{html.escape(type(error).__name__)}</p>"
        )
    figures = []
    for figure in sorted((path / "figures").glob("*.png")):
        target = out / f"study_{figure.name}"
        shutil.copyfile(figure, target)
        figures.append(f'<img src="{target.name}" alt="{html.escape(figure.stem)}">')
    notes = "".join(
        f"<li>{html.escape(str(summary[key]))}</li>"
        for key in ("censoring", "episodes", "stop_when")
        if summary.get(key)
    )
    return (
        f"<h2>Study {html.escape(str(summary.get('study', path.name)))}</h2>"
        "<p>IQM [95% stratified-bootstrap CI] over the seeds of each arm (rliable); "
        "success rate with its Wilson interval.</p>"
        f"{_html_table(rows, 'study')}"
        + (
            "<p>The final policies on the held-out goals (goal.held_out): seeds circling "
            f"each.</p>{_html_table(held_out, 'held_out')}"
            if held_out
            else ""
        )
        + f"<ul>{notes}</ul>{''.join(figures)}"
    )
