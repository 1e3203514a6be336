"""Every results table with kept rows is regenerated from them and found in docs/results.md.

Each such table follows a bash block whose command is ``python -m circle_agent.study STUDY
... study.reuse=docs/results/<csv> study.launch=false``: the test runs that command's
statistics in-process from the kept rows (no training) and compares the Markdown with the
table printed after the block, cell for cell.
"""

from __future__ import annotations

import re
import shlex

import pytest

from tests.conftest import REPO_ROOT

PAGE = REPO_ROOT / "docs" / "results.md"
BLOCK = re.compile(r"^```bash\n(.*?)^```\n", re.DOTALL | re.MULTILINE)


def reuse_commands() -> list[tuple[int, list[str], str]]:
    """``(line, study args, the page from the first table after the block)`` for each
    kept-rows command."""
    text = PAGE.read_text()
    found = []
    for match in BLOCK.finditer(text):
        for command in match.group(1).replace("\\\n", " ").splitlines():
            argv = shlex.split(command, comments=True)
            if argv[:3] != ["python", "-m", "circle_agent.study"]:
                continue
            if "study.launch=false" not in argv or not any(
                a.startswith("study.reuse=") for a in argv
            ):
                continue
            rest = text[match.end() :]
            table = re.search(r"^\|", rest, re.MULTILINE)  # the first table after the block
            line = text[: match.start()].count("\n") + 1
            found.append((line, argv[3:], rest[table.start() :] if table else ""))
    return found


def test_the_results_page_regenerates_its_kept_tables():
    assert len(reuse_commands()) >= 5
    kept = {p.name for p in (REPO_ROOT / "docs" / "results").glob("*.csv")}
    named = {
        m
        for _, args, _ in reuse_commands()
        for m in re.findall(r"docs/results/(\w+\.csv)", " ".join(args))
    }
    assert named == kept  # every kept CSV has its table on the page


@pytest.mark.parametrize(("line", "args", "table"), reuse_commands(), ids=lambda v: str(v)[:30])
def test_a_kept_table_is_what_its_rows_give(line, args, table, tmp_path, monkeypatch):
    from circle_agent.study.__main__ import collect
    from circle_agent.study.markdown import markdown_table
    from circle_agent.study.results import summarise
    from circle_agent.study.runner import run_study
    from circle_agent.study.spec import load_study, parse_command_line

    monkeypatch.chdir(REPO_ROOT)  # the commands name the CSVs from the repository root
    study, options = parse_command_line(load_study(args[0]), [*args[1:], f"study.dir={tmp_path}"])
    plans, _ = run_study(study, options)
    rows, missing, _ = collect(plans)
    stops = any(str(plan.composed["train"]["stop_when"]) != "never" for plan in plans)
    summary = summarise(study, options.dir, rows, missing, options.reps, stops)
    assert table, f"docs/results.md:{line}: no table after the command"
    # The command's tables (the main one, and the convergence one of a study whose seeds
    # ran their whole budget), one after the other.
    assert table.startswith(markdown_table(summary) + "\n")


def test_a_cell_with_nothing_to_say_reads_n_a():
    from circle_agent.reporting.study_tables import summary_rows

    def arm(censored, overrides):
        frames = {"iqm": 200_000.0, "ci95": [200_000.0, 200_000.0], "n": 5, "censored": censored}
        if censored < 5:
            frames.update(iqm=90_000.0, ci95=[80_000.0, 120_000.0])
        return {
            "overrides": overrides,
            "n": 5,
            "success_rate": {"successes": 5 - censored, "ci95": [0.0, 0.43]},
            "metrics": {"frames_to_circling": frames},
        }

    summary = {
        "reference": "a",
        "arms": {"a": arm(5, []), "b": arm(5, ["x=1"]), "c": arm(2, ["x=2"])},
        "probability_of_improvement": {
            "frames_to_circling": {
                "b": {"value": 0.5, "ci95": [0.5, 0.5]},
                "c": {"value": 0.8, "ci95": [0.6, 1.0]},
            }
        },
    }
    a, b, c = summary_rows(summary)
    assert a["frames to circling"] == b["frames to circling"] == "n/a (5 censored)"
    assert b["P(fewer frames than a)"] == "n/a (all ties)"
    assert c["frames to circling"] == "90,000 [80,000, 120,000] (2 censored)"
    assert c["P(fewer frames than a)"] == "0.80 [0.60, 1.00]"
