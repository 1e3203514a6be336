"""``python -m circle_agent.study.markdown STUDY_DIR [oracle=M]``: a study's tables, as Markdown.

Prints the study dir's ``summary.json`` (run or rerun the study first) as the
Markdown tables of :mod:`circle_agent.reporting.study_tables`, which the
dashboard shows too: per arm the success rate and the IQM [95% CI] of each
metric, and, where the arms were evaluated on held-out goals, the seeds that
circle each of them. ``oracle=M`` (metres) is the oracle's radius error for
the "x oracle" column (default: the one ``python -m circle_agent.evaluate
policy=oracle`` measured, passed in so that this command builds nothing). The
tables in docs/results.md are this command's output.

Example: python -m circle_agent.study.markdown outputs/studies/ablation oracle=0.00138
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

from circle_agent.reporting.study_tables import (
    ORACLE_RADIUS_ERROR,
    Row,
    columns,
    convergence_rows,
    held_out_rows,
    summary_rows,
)
from circle_agent.run.help import plain


def _code(text: str) -> str:
    return f"`{text}`"


def _markdown(rows: list[Row]) -> str:
    header = columns(rows)
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(row.get(key, "") for key in header) + " |" for row in rows]
    return "\n".join(lines)


def markdown_table(summary: dict[str, Any], oracle: float = ORACLE_RADIUS_ERROR) -> str:
    """The Markdown tables of a study's ``summary.json``: the main one, the convergence
    one where every seed ran its whole budget, and the held-out one where arms were
    evaluated on held-out goals."""
    tables = [_markdown(summary_rows(summary, oracle, _code))]
    if convergence := convergence_rows(summary, oracle, _code):
        tables.append(_markdown(convergence))
    if held_out := held_out_table(summary):
        tables.append(held_out)
    return "\n\n".join(tables)


def held_out_table(summary: dict[str, Any]) -> str:
    """The Markdown table of the final policies on the held-out goals; ``""`` if none."""
    rows = held_out_rows(summary, _code)
    return _markdown(rows) if rows else ""


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if not args or args[0] in ("-h", "--help"):
        usage = "usage: python -m circle_agent.study.markdown STUDY_DIR [oracle=METRES]"
        print(f"{usage}\n\n{plain(__doc__).strip()}", file=sys.stdout if args else sys.stderr)
        return 0 if args else 2
    study_dir, oracle = Path(args[0]), ORACLE_RADIUS_ERROR
    for arg in args[1:]:
        key, _, value = arg.partition("=")
        if key != "oracle":
            print(f"error: {arg}: expected oracle=METRES", file=sys.stderr)
            return 2
        try:
            oracle = float(value)
        except ValueError:
            print(f"error: oracle={value}: not a number of metres", file=sys.stderr)
            return 2
    path = study_dir / "summary.json"
    try:
        summary = json.loads(path.read_text())
        table = markdown_table(summary, oracle)
    except (OSError, ValueError, KeyError, TypeError) as error:
        print(f"error: {path}: {type(error).__name__}: {error}", file=sys.stderr)
        return 2
    print(table)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
