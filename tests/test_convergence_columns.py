"""The convergence columns of a study row, read from a job's evaluations."""

from __future__ import annotations

import pytest

from circle_agent.reporting.study_tables import ORACLE_RADIUS_ERROR
from circle_agent.study.jobs import Job
from circle_agent.study.results import convergence_columns, result_row

# (frames, circling, radius error, centre offset) of each evaluation
EVALUATIONS = [
    (5000, 0, 2.0, 1.5),
    (10000, 1, 0.20, 0.10),
    (15000, 0, 3.0, 2.0),
    (20000, 1, 0.015, 0.01),
    (25000, 1, 0.03, 0.02),
]


def _job(tmp_path, evaluations, stop_when="never"):
    lines = ["step,name,value"]
    for frames, circling, error, offset in evaluations:
        lines += [f"{frames},train/q_loss,1.0", f"{frames},eval/circling,{circling}",
                  f"{frames},eval/radius_error,{error}", f"{frames},eval/center_offset,{offset}"]
    (tmp_path / "scalars.csv").write_text("\n".join(lines) + "\n")
    final = evaluations[-1] if evaluations else (0, 0, 1.0, 1.0)
    summary = {
        "frames": 25000, "episodes": 64, "wall_time_s": 10.0,
        "first_circling_frames": 10000, "first_circling_wall_time_s": 4.0,
        "first_circling_episodes": 1.0, "circling_rate": 0.75,
        "final_eval": {"radius_error": final[2], "center_offset": final[3],
                       "circling": bool(final[1])},
    }
    config = {"collector": {"total_frames": 25000}, "train": {"stop_when": stop_when},
              "env": {"num_robots": 32}, "eval": {"precise_max_radius_error": 0.02},
              "seed": 0}
    return Job(tmp_path, "finished", summary=summary, config=config)


def test_the_columns_come_from_the_evaluations_after_the_first_circling_one(tmp_path):
    columns = convergence_columns(_job(tmp_path, EVALUATIONS), 0.02)
    # three evaluations after the first circling one (at 10k), two of them circle
    assert columns["circling_rate_after_first"] == pytest.approx(2 / 3)
    # the best: circling, then the lowest radius error
    assert columns["best_radius_error"] == pytest.approx(0.015)
    assert columns["best_center_offset"] == pytest.approx(0.01)
    assert columns["frames_to_precise"] == 20000
    assert columns["precise_max_radius_error"] == 0.02
    assert columns["final_over_oracle"] == pytest.approx(0.03 / ORACLE_RADIUS_ERROR)


def test_a_tighter_threshold_leaves_the_run_without_a_precise_circle(tmp_path):
    columns = convergence_columns(_job(tmp_path, EVALUATIONS), 0.01)
    assert columns["frames_to_precise"] is None
    assert columns["precise_max_radius_error"] == 0.01


def test_a_run_that_stopped_at_its_first_success_has_no_precision_columns(tmp_path):
    columns = convergence_columns(_job(tmp_path, EVALUATIONS[:2], "circling"), 0.02)
    assert columns["frames_to_precise"] is None
    assert columns["precise_max_radius_error"] is None
    assert columns["circling_rate_after_first"] is None  # nothing after the first success


def test_the_row_carries_the_columns(tmp_path):
    row = result_row("default", 0, _job(tmp_path, EVALUATIONS), 0.02)
    assert row["frames_to_precise"] == 20000
    assert row["final_radius_error"] == pytest.approx(0.03)


def test_the_study_tables_show_convergence_only_for_runs_of_the_whole_budget(tmp_path):
    from circle_agent.study.markdown import markdown_table
    from circle_agent.study.results import summarise
    from circle_agent.study.spec import Arm, Study

    rows = []
    for seed in range(4):
        (tmp_path / f"s{seed}").mkdir()
        job = _job(tmp_path / f"s{seed}", EVALUATIONS[: 3 + seed % 3])
        rows.append(result_row("default", seed, job, 0.02))
    study = Study("convergence", tmp_path, (Arm("default", (), 4),), "default")
    summary = summarise(study, tmp_path, rows, {}, reps=100)
    metrics = summary["arms"]["default"]["metrics"]
    # seeds 0 and 3 end at 15k frames (no precise circle: censored at the 25k budget)
    assert metrics["frames_to_precise"]["censored"] == 2
    assert metrics["circling_rate_after_first"]["min"] == 0.0
    table = markdown_table(summary)
    assert "frames to a 0.02 m circle" in table and "best radius error (m)" in table
    for row in rows:
        row["precise_max_radius_error"] = row["frames_to_precise"] = None  # stopped runs
    assert "frames to a" not in markdown_table(summarise(study, tmp_path, rows, {}, reps=100))
