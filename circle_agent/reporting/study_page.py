"""The study section of the dashboard: a study dir's ``summary.json`` as a table.

``python -m circle_agent.study`` writes ``results.csv``, ``summary.json``
(IQM and 95% CIs per arm and metric, success rates, probabilities of
improvement) and ``figures/``; ``python -m circle_agent.report STUDY_DIR``
shows them with this section above the usual per-job report: the tables of
:mod:`~.study_tables`, as docs/results.md prints them.
"""

from __future__ import annotations

import html
import json
import shutil
from pathlib import Path

from circle_agent.reporting.study_tables import Row, columns, held_out_rows, summary_rows

RESULTS_CSV = "results.csv"
SUMMARY_JSON = "summary.json"


def is_study_dir(path: Path) -> bool:
    """Whether ``path`` holds a study's outputs (a run dir has no ``results.csv``)."""
    return (path / RESULTS_CSV).is_file() and (path / SUMMARY_JSON).is_file()


def _html_table(rows: list[Row], table_id: str) -> str:
    header = columns(rows) or ["arm"]
    head = "".join(f"<th>{html.escape(c)}</th>" for c in header)
    body = "".join(
        "<tr>" + "".join(f"<td>{html.escape(row.get(c, ''))}</td>" for c in header) + "</tr>"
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
        rows, held_out = summary_rows(summary), held_out_rows(summary)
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
