"""``python -m circle_agent.study.robustness``: the final policies of a study's arms under
the perturbations, one CSV row each, and the table with intervals."""

from __future__ import annotations

import csv
import shutil

import pytest

from circle_agent.run.checkpoint import CHECKPOINT_DIR, LATEST
from circle_agent.study.robustness import main, table
from circle_agent.tasks.turtlebot.perturbations import SWEEP
from tests.conftest import agent_for, checkpoint_for, compose_config, exploration_for

SHORT = ["eval.steps=60", "eval.window_start=20"]


def test_each_final_policy_gives_one_row_per_setting_and_a_rerun_reads_them_back(
    tmp_path, capsys
):
    cfg = compose_config(SHORT)
    for arm, seeds in (("default", (0, 1)), ("randomized", (0,))):
        for seed in seeds:
            job = tmp_path / arm / f"seed{seed}"
            checkpoint_for(agent_for(cfg), exploration_for(cfg), {}, cfg).save(
                job / CHECKPOINT_DIR / LATEST
            )
    out = tmp_path / "rows.csv"
    args = [f"default={tmp_path / 'default'}", f"randomized={tmp_path / 'randomized'}",
            f"csv={out}", "reps=200"]
    assert main(args) == 0
    printed = capsys.readouterr().out.splitlines()
    with out.open() as file:
        rows = list(csv.DictReader(file))
    settings = 1 + sum(len(levels) for levels in SWEEP.values())
    assert len(rows) == 3 * settings
    assert {(row["arm"], row["seed"]) for row in rows} == {
        ("default", "0"), ("default", "1"), ("randomized", "0")}
    assert printed[0].startswith("| perturbation | strength | `default` circling |")
    assert len(printed) == 2 + settings + 1 and printed[-1] == f"rows: {out}"
    before = out.read_text()
    assert main(args) == 0  # nothing left to compute: the rows are read back
    assert out.read_text() == before
    shutil.rmtree(tmp_path / "default")
    shutil.rmtree(tmp_path / "randomized")
    capsys.readouterr()
    assert main(args) == 0  # the job dirs gone: the table again from the kept rows
    assert capsys.readouterr().out.splitlines() == printed


def test_the_table_counts_circling_seeds_and_trims_the_radius_errors():
    rows = [
        {"arm": "a", "seed": seed, "perturbation": "none", "strength": "-",
         "circling": seed < 3, "radius_error": error, "center_offset": 0.0}
        for seed, error in enumerate([0.01, 0.02, 0.03, 9.0])
    ]
    text = table(rows, ["a", "b"], reps=200)
    cells = text.splitlines()[2].split(" | ")
    assert cells[2].startswith("3/4 [")
    assert cells[3].startswith("0.025 [")  # the mean of the middle two of four
    assert text.splitlines()[2].endswith("| - | - |")  # arm b has no rows


def test_a_bad_argument_is_one_line_and_exit_2(tmp_path, capsys):
    assert main([]) == 2
    assert main([f"default={tmp_path}", f"csv={tmp_path / 'none.csv'}"]) == 2
    assert main(["default"]) == 2
    assert "no seed<k>/checkpoints/latest.pt there, and no rows" in capsys.readouterr().err


def test_the_kept_robustness_table_is_what_its_rows_give():
    from circle_agent.study.robustness import read_rows
    from tests.conftest import REPO_ROOT

    kept = REPO_ROOT / "docs" / "results" / "robustness" / "randomize.csv"
    page = (REPO_ROOT / "docs" / "results.md").read_text()
    assert "csv=docs/results/robustness/randomize.csv" in page  # its command
    assert table(read_rows(kept), ["default", "randomized"], reps=10_000) in page


def test_the_oracle_arm_is_one_rollout_per_setting_computed_once(tmp_path, capsys, monkeypatch):
    import circle_agent.run.evaluate_cli as evaluate_cli
    import circle_agent.study.robustness as robustness

    compose = evaluate_cli.compose_config
    monkeypatch.setattr(evaluate_cli, "compose_config",
                        lambda overrides: compose([*overrides, *SHORT]))
    cfg = compose_config(SHORT)
    job = tmp_path / "default" / "seed0"
    checkpoint_for(agent_for(cfg), exploration_for(cfg), {}, cfg).save(
        job / CHECKPOINT_DIR / LATEST)
    out = tmp_path / "rows.csv"
    args = [f"default={tmp_path / 'default'}", "oracle=true", f"csv={out}", "reps=200"]
    assert main(args) == 0
    printed = capsys.readouterr().out.splitlines()
    with out.open() as file:
        oracle = [row for row in csv.DictReader(file) if row["arm"] == "oracle"]
    assert len(oracle) == 1 + sum(len(levels) for levels in SWEEP.values())
    assert {row["seed"] for row in oracle} == {"0"}
    assert printed[0].endswith("| `oracle` circling | `oracle` radius error (m) |")
    unperturbed = printed[2].split(" | ")
    assert unperturbed[4] in ("yes", "no") and float(unperturbed[5].rstrip(" |")) >= 0
    monkeypatch.setattr(robustness, "oracle_rows", lambda: pytest.fail("computed again"))
    assert main(args) == 0 and capsys.readouterr().out.splitlines() == printed
    assert main([*args[:1], "oracle=maybe", *args[2:]]) == 2


def test_the_kept_default_table_with_the_oracle_is_what_its_rows_give():
    from circle_agent.study.robustness import read_rows
    from tests.conftest import REPO_ROOT

    kept = REPO_ROOT / "docs" / "results" / "robustness" / "default.csv"
    page = (REPO_ROOT / "docs" / "results.md").read_text()
    assert "oracle=true csv=docs/results/robustness/default.csv" in " ".join(page.split())
    assert table(read_rows(kept), ["default", "oracle"], reps=10_000) in page
