"""The dashboard's study section: a study dir's summary.json as a table."""

from __future__ import annotations

import json

from circle_agent.reporting.dashboard import find_jobs
from circle_agent.reporting.study_page import study_section
from circle_agent.reporting.study_tables import held_out_rows, summary_rows

SUMMARY = {
    "study": "ablation",
    "reference": "default",
    "censoring": "censored at the budget",
    "arms": {
        "default": {
            "overrides": ["train.stop_when=circling"],
            "n": 10,
            "success_rate": {"value": 1.0, "ci95": [0.72, 1.0], "successes": 10},
            "metrics": {"frames_to_circling": {"iqm": 71851.0, "ci95": [60117.0, 84352.0]}},
        },
        "obs_xy": {
            "overrides": ["train.stop_when=circling", "env.obs=xy"],
            "n": 5,
            "success_rate": {"value": 0.0, "ci95": [0.0, 0.43], "successes": 0},
            "metrics": {"final_radius_error": {"iqm": 1.65, "ci95": [0.95, 2.32]}},
        },
    },
    "probability_of_improvement": {
        "frames_to_circling": {"obs_xy": {"value": 0.0, "ci95": [0.0, 0.0]}}
    },
}


def _study_dir(tmp_path, summary_text: str):
    study = tmp_path / "study"
    (study / "figures").mkdir(parents=True)
    (study / "results.csv").write_text("arm,seed\ndefault,0\n")
    (study / "summary.json").write_text(summary_text)
    (study / "figures" / "intervals.png").write_bytes(b"\x89PNG")
    return study


def test_study_rows_give_iqm_intervals_success_and_improvement():
    rows = {row["arm"]: row for row in summary_rows(SUMMARY, oracle=0.5)}
    assert rows["default"]["circled"] == "10/10 [0.72, 1.00]"
    assert rows["default"]["frames to circling"] == "71,851 [60,117, 84,352]"
    assert rows["obs_xy"]["final radius error (m)"] == "1.650 [0.950, 2.320]"
    assert rows["obs_xy"]["x oracle"] == "3"  # 1.65 m over the oracle's 0.5 m
    assert rows["default"]["final radius error (m)"] == "-"  # not in its summary
    assert rows["obs_xy"]["P(fewer frames than default)"] == "0.00 [0.00, 0.00]"
    assert rows["default"]["P(fewer frames than default)"] == "-"
    # The overrides every arm has are left out of each arm's own.
    assert rows["default"]["overrides"] == "-" and rows["obs_xy"]["overrides"] == "env.obs=xy"


def test_study_section_copies_figures_and_names_a_damaged_summary(tmp_path):
    study = _study_dir(tmp_path, json.dumps(SUMMARY))
    out = tmp_path / "out"
    out.mkdir()
    page = study_section(study, out)
    assert '<table id="study">' in page and "obs_xy" in page
    assert (out / "study_intervals.png").is_file()
    (study / "summary.json").write_text('{"arms": ')
    assert "unreadable" in study_section(study, out)
    assert study_section(tmp_path, out) == ""  # not a study dir


def test_find_jobs_leaves_the_study_summary_out(tmp_path):
    study = _study_dir(tmp_path, json.dumps(SUMMARY))
    assert find_jobs(study) == []


def test_held_out_goals_get_their_own_table(tmp_path):
    assert held_out_rows(SUMMARY) == []  # no arm was evaluated on held-out goals
    summary = json.loads(json.dumps(SUMMARY))
    summary["arms"]["default"]["held_out"] = {
        "goals": {
            "R1.5_c0_0": {"value": 0.8, "ci95": [0.49, 0.94], "successes": 8},
            "R3.5_c0_0": {"value": 1.0, "ci95": [0.72, 1.0], "successes": 10},
        },
        "all_but_one": {"value": 1.0, "ci95": [0.72, 1.0], "successes": 10},
        "radius_error": {"iqm": 0.1, "ci95": [0.08, 0.12], "n": 10},
    }
    (row,) = held_out_rows(summary)
    assert row["circles R1.5_c0_0"] == "8/10 [0.49, 0.94]"
    assert row["circles 1+ of 2 inside"] == "10/10 [0.72, 1.00]"
    assert row["held-out radius error (m)"] == "0.100 [0.080, 0.120]"
    out = tmp_path / "out"
    out.mkdir()
    page = study_section(_study_dir(tmp_path, json.dumps(summary)), out)
    assert '<table id="held_out">' in page and "circles R3.5_c0_0" in page
