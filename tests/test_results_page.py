"""Every table of docs/results.md is rebuilt from the kept rows of docs/results/.

A study's tables follow a bash block whose command is ``python -m circle_agent.study STUDY
... study.reuse=docs/results/<csv> study.launch=false``: the test runs that command's
statistics in-process from the kept rows (no training) and compares the Markdown with the
tables printed after the block, cell for cell. A robustness table follows a block whose
``python -m circle_agent.study.robustness ARM=DIR ... csv=docs/results/robustness/<csv>``
reads its rows back from that CSV (the job dirs are not needed). No other table is on the
page.
"""

from __future__ import annotations

import functools
import re
import shlex

import pytest

from tests.conftest import REPO_ROOT

PAGE = REPO_ROOT / "docs" / "results.md"
RESULTS = REPO_ROOT / "docs" / "results"
BLOCK = re.compile(r"^```bash\n(.*?)^```\n", re.DOTALL | re.MULTILINE)
TABLE = re.compile(r"^\|.*\n(?:^\|.*\n?)*", re.MULTILINE)
ROBUSTNESS = ["python", "-m", "circle_agent.study.robustness"]


def kept_commands() -> list[tuple[int, list[str], str]]:
    """``(line, argv, the page after the block)`` for each command that rebuilds tables from
    kept rows."""
    text = PAGE.read_text()
    found = []
    for match in BLOCK.finditer(text):
        for command in match.group(1).replace("\\\n", " ").splitlines():
            argv = shlex.split(command, comments=True)
            study = argv[:3] == ["python", "-m", "circle_agent.study"] and (
                "study.launch=false" in argv and any(a.startswith("study.reuse=") for a in argv)
            )
            robustness = argv[:3] == ROBUSTNESS and any(
                a.startswith("csv=docs/results/") for a in argv
            )
            if study or robustness:
                line = text[: match.start()].count("\n") + 1
                found.append((line, argv, text[match.end() :]))
    return found


@functools.cache
def rebuilt(index: int) -> str:
    """The Markdown that the page's ``index``-th kept-rows command prints."""
    import tempfile

    from circle_agent.study.__main__ import collect
    from circle_agent.study.markdown import markdown_table
    from circle_agent.study.results import summarise
    from circle_agent.study.robustness import read_rows, table
    from circle_agent.study.runner import run_study
    from circle_agent.study.spec import load_study, parse_command_line

    argv = kept_commands()[index][1]
    if argv[:3] == ROBUSTNESS:
        options = dict(a.partition("=")[::2] for a in argv[3:])
        rows = read_rows(REPO_ROOT / options.pop("csv"))
        reps = int(options.pop("reps", 10_000))
        return table(rows, list(options), reps)
    with tempfile.TemporaryDirectory() as tmp:
        study, options = parse_command_line(load_study(argv[3]), [*argv[4:], f"study.dir={tmp}"])
        plans, _ = run_study(study, options)
        rows, missing, _ = collect(plans)
        stops = any(str(plan.composed["train"]["stop_when"]) != "never" for plan in plans)
        summary = summarise(study, options.dir, rows, missing, options.reps, stops)
    # The command's tables (the main one, the convergence one of a study whose seeds ran
    # their whole budget, the held-out one), one after the other.
    return markdown_table(summary)


def test_every_kept_csv_is_named_by_a_command_on_the_page():
    assert len(kept_commands()) >= 5
    kept = {p.relative_to(RESULTS).as_posix() for p in RESULTS.rglob("*.csv")}
    named = {
        m
        for _, argv, _ in kept_commands()
        for m in re.findall(r"docs/results/([\w/]+\.csv)", " ".join(argv))
    }
    assert named == kept


@pytest.mark.parametrize(
    "index", range(len(kept_commands())),
    ids=[f"line{line}-{argv[2]}" for line, argv, _ in kept_commands()],
)
def test_a_kept_table_is_what_its_rows_give(index, monkeypatch):
    line, argv, rest = kept_commands()[index]
    monkeypatch.chdir(REPO_ROOT)  # the commands name the CSVs from the repository root
    if argv[:3] == ROBUSTNESS:  # the first perturbation table after the block
        table = re.search(r"^\| perturbation \|", rest, re.MULTILINE)
    else:  # the first table after the block
        table = re.search(r"^\|", rest, re.MULTILINE)
    assert table, f"docs/results.md:{line}: no table after the command"
    assert rest[table.start() :].startswith(rebuilt(index) + "\n")


def test_every_table_on_the_page_is_rebuilt_from_kept_rows(monkeypatch):
    monkeypatch.chdir(REPO_ROOT)
    outputs = [rebuilt(index) for index in range(len(kept_commands()))]
    text = PAGE.read_text()
    for match in TABLE.finditer(text):
        line = text[: match.start()].count("\n") + 1
        assert any(match.group(0).rstrip("\n") in out for out in outputs), (
            f"docs/results.md:{line}: a table no kept-rows command on the page rebuilds"
        )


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
