"""Every table of the results pages (docs/results.md, docs/report.md) is rebuilt from the
kept rows of docs/results/, and no other page of the docs holds a results table.

A study's tables follow a bash block whose command is ``python -m circle_agent.study STUDY
... study.reuse=docs/results/<csv> study.launch=false``: the test runs that command's
statistics in-process from the kept rows (no training) and compares the Markdown with the
tables printed after the block, cell for cell. A robustness table follows a block whose
``python -m circle_agent.study.robustness ARM=DIR ... csv=docs/results/robustness/<csv>``
reads its rows back from that CSV (the job dirs are not needed). No other table is on
those pages; README.md's excerpts of them are rows of the rebuilt tables.
"""

from __future__ import annotations

import functools
import re
import shlex

import pytest

from tests.conftest import REPO_ROOT

PAGES = [REPO_ROOT / "docs" / "results.md", REPO_ROOT / "docs" / "report.md"]
RESULTS_HEADERS = ("| arm |", "| perturbation |", "| preset |", "| seed |")
"""How a results table starts: a study's (by arm), a robustness table or per-seed rows."""
RESULTS = REPO_ROOT / "docs" / "results"
BLOCK = re.compile(r"^```bash\n(.*?)^```\n", re.DOTALL | re.MULTILINE)
TABLE = re.compile(r"^\|.*\n(?:^\|.*\n?)*", re.MULTILINE)
ROBUSTNESS = ["python", "-m", "circle_agent.study.robustness"]


def kept_commands() -> list[tuple[str, int, list[str], str]]:
    """``(page, line, argv, the page after the block)`` for each command that rebuilds tables
    from kept rows."""
    found = []
    for page in PAGES:
        text = page.read_text()
        for match in BLOCK.finditer(text):
            for command in match.group(1).replace("\\\n", " ").splitlines():
                argv = shlex.split(command, comments=True)
                study = argv[:3] == ["python", "-m", "circle_agent.study"] and (
                    "study.launch=false" in argv
                    and any(a.startswith("study.reuse=") for a in argv)
                )
                robustness = argv[:3] == ROBUSTNESS and any(
                    a.startswith("csv=docs/results/") for a in argv
                )
                if study or robustness:
                    line = text[: match.start()].count("\n") + 1
                    found.append((f"docs/{page.name}", line, argv, text[match.end() :]))
    return found


@functools.cache
def rebuilt(index: int) -> str:
    """The Markdown that the page's ``index``-th kept-rows command prints."""
    import tempfile

    from circle_agent.study.__main__ import collect
    from circle_agent.study.markdown import markdown_table
    from circle_agent.study.results import summarise
    from circle_agent.study.robustness import parse_command, read_rows, table
    from circle_agent.study.runner import run_study
    from circle_agent.study.spec import load_study, parse_command_line

    argv = kept_commands()[index][2]
    if argv[:3] == ROBUSTNESS:
        command = parse_command(argv[3:])
        return table(read_rows(REPO_ROOT / command.csv), command.names, command.reps)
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
        for _, _, argv, _ in kept_commands()
        for m in re.findall(r"docs/results/([\w/]+\.csv)", " ".join(argv))
    }
    assert named == kept


@pytest.mark.parametrize(
    "index", range(len(kept_commands())),
    ids=[f"{page[5:-3]}{line}-{argv[2]}" for page, line, argv, _ in kept_commands()],
)
def test_a_kept_table_is_what_its_rows_give(index, monkeypatch):
    page, line, argv, rest = kept_commands()[index]
    monkeypatch.chdir(REPO_ROOT)  # the commands name the CSVs from the repository root
    if argv[:3] == ROBUSTNESS:  # the first perturbation table after the block
        table = re.search(r"^\| perturbation \|", rest, re.MULTILINE)
    else:  # the first table after the block
        table = re.search(r"^\|", rest, re.MULTILINE)
    assert table, f"{page}:{line}: no table after the command"
    assert rest[table.start() :].startswith(rebuilt(index) + "\n")


@pytest.mark.parametrize("page", PAGES, ids=lambda page: page.name)
def test_every_table_on_a_results_page_is_rebuilt_from_kept_rows(page, monkeypatch):
    monkeypatch.chdir(REPO_ROOT)
    outputs = [rebuilt(index) for index, command in enumerate(kept_commands())
               if command[0] == f"docs/{page.name}"]
    text = page.read_text()
    for match in TABLE.finditer(text):
        line = text[: match.start()].count("\n") + 1
        assert any(match.group(0).rstrip("\n") in out for out in outputs), (
            f"docs/{page.name}:{line}: a table no kept-rows command on the page rebuilds"
        )


def test_no_other_page_holds_a_results_table():
    for page in sorted((REPO_ROOT / "docs").glob("*.md")):
        if page in PAGES:
            continue
        for match in TABLE.finditer(page.read_text()):
            assert not match.group(0).startswith(RESULTS_HEADERS), (
                f"{page.name}: a results table off the results pages"
            )


def test_the_readmes_robustness_rows_are_the_kept_tables(monkeypatch):
    monkeypatch.chdir(REPO_ROOT)
    index = next(i for i, (_, _, argv, _) in enumerate(kept_commands())
                 if "csv=docs/results/robustness/default.csv" in argv)
    kept = {}
    for row in rebuilt(index).splitlines()[2:]:
        perturbation, strength, circling, error, _, oracle = row.strip("| ").split(" | ")
        kept[perturbation, strength] = [circling.split(" [")[0], error, oracle]
    readme = (REPO_ROOT / "README.md").read_text()
    start = readme.index("| perturbation | strength | seeds circling |")
    rows = TABLE.match(readme, start).group(0).strip().splitlines()[2:]
    assert len(rows) >= 5
    for row in rows:
        perturbation, strength, *cells = row.strip("| ").split(" | ")
        assert cells == kept[perturbation, strength], row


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


def test_the_readmes_numbers_at_a_glance_are_on_the_results_page():
    readme = (REPO_ROOT / "README.md").read_text()
    start = readme.index("| what | seeds 0-9 | seeds 100-109 | source |")
    rows = TABLE.match(readme, start).group(0).strip().splitlines()[2:]
    tables = "\n".join(match.group(0) for match in TABLE.finditer(PAGES[0].read_text()))
    checked = 0
    for row in rows:
        what, *cells, _source = row.strip("| ").split(" | ")
        for cell in cells:
            if worst := re.search(r"\(worst seed ([\d.]+)\)", cell):
                assert f"], {worst[1]} |" in tables, (what, cell)
                checked += 1
            number = re.sub(r" m\b|\s*\(worst seed [\d.]+\)", "", cell).strip()
            if "[" in number:
                assert number in tables, (what, cell)
                checked += 1
    assert checked >= 6
