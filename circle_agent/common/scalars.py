"""The run dir's ``scalars.csv``: every logged scalar in long format, written by
``run/loggers.py`` whatever the logger, and read back by the dashboard and the study."""

from __future__ import annotations

import csv
from pathlib import Path

SCALARS_CSV = "scalars.csv"
"""Every logged scalar, also kept in the run dir whatever the logger (for reports)."""


def append_scalars(path: Path, step: int, metrics: dict[str, float]) -> None:
    """Append ``step,name,value`` rows (long format: metrics differ from row to row)."""
    new = not path.exists()
    with path.open("a", newline="") as file:
        writer = csv.writer(file)
        if new:
            writer.writerow(["step", "name", "value"])
        writer.writerows([step, name, f"{float(value):.8g}"] for name, value in metrics.items())


def read_scalars(
    path: Path, bad_rows: list[int] | None = None
) -> dict[str, list[tuple[int, float]]]:
    """``{name: [(step, value), ...]}`` from :func:`append_scalars` output.

    A row that does not parse (e.g. the half-written last line of a killed run)
    raises ``ValueError``, or, given a ``bad_rows`` list, is skipped and its line
    number appended there.
    """
    series: dict[str, list[tuple[int, float]]] = {}
    with path.open(newline="") as file:
        reader = csv.DictReader(file)
        for row in reader:
            try:
                point = (int(row["step"]), float(row["value"]))
            except (KeyError, TypeError, ValueError) as error:
                if bad_rows is None:
                    raise ValueError(f"{path}: line {reader.line_num}: {error}") from None
                bad_rows.append(reader.line_num)
                continue
            series.setdefault(row["name"], []).append(point)
    return series
