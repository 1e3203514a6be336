"""The dashboard over run dirs with damaged or half-written files: it names each bad
file and reports the other jobs."""

from __future__ import annotations

import json

import pytest

from circle_agent.common.scalars import SCALARS_CSV, append_scalars
from circle_agent.report import main as report

FINAL = {"return": 10.0, "radius_error": 0.2, "center_offset": 0.1, "laps": 1.5, "circling": True}


def make_job(run_dir, seed: int, radius_error: float) -> None:
    (run_dir / ".hydra").mkdir(parents=True)
    (run_dir / ".hydra" / "overrides.yaml").write_text(f"- seed={seed}\n")
    for step in (320, 640):
        append_scalars(run_dir / SCALARS_CSV, step, {"eval/radius_error": radius_error + step})
    summary = {"frames": 640, "final_eval": {**FINAL, "radius_error": radius_error}}
    (run_dir / "summary.json").write_text(json.dumps(summary))


@pytest.mark.parametrize(
    ("damaged", "content", "jobs_left"),
    [
        ("summary.json", '{"frames": 640, "final_ev', 2),  # half-written
        ("summary.json", "[1, 2]", 2),  # JSON, but not a summary
        ("summary.json", b"\xff\xfe\x00binary", 2),
        (".hydra/overrides.yaml", "- seed=1\n- [unclosed\n", 2),
        (SCALARS_CSV, "step,name,value\n320,eval/radius_error,0.5\n640,eval/radius_er", 3),
    ],
)
def test_the_report_names_a_damaged_file_and_shows_the_other_jobs(
    tmp_path, capsys, damaged, content, jobs_left
):
    sweep = tmp_path / "sweep"
    for seed, error in enumerate((0.1, 0.2, 0.6)):
        make_job(sweep / str(seed), seed, error)
    bad = sweep / "1" / damaged
    if isinstance(content, bytes):
        bad.write_bytes(content)
    else:
        bad.write_text(content)
    assert report([str(sweep)]) == 0
    captured = capsys.readouterr()
    warnings = [line for line in captured.err.splitlines() if line.startswith("warning: ")]
    assert len(warnings) == 1 and str(bad) in warnings[0]
    page = (sweep / "report" / "report.html").read_text()
    assert f"{jobs_left} jobs in 1 group " in " ".join(page.split()) and str(bad) in page
    # The final radius errors of the jobs read: median [min, max].
    assert ("0.2 [0.1, 0.6]" if jobs_left == 3 else "0.35 [0.1, 0.6]") in page


def test_only_damaged_jobs_is_one_line_and_exit_2(tmp_path, capsys):
    make_job(tmp_path / "0", 0, 0.1)
    (tmp_path / "0" / "summary.json").write_text("{")
    assert report([str(tmp_path)]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and "summary.json" in lines[0] and lines[0].startswith("error: ")


def test_a_study_reads_the_rows_before_a_half_written_scalars_line(tmp_path):
    from circle_agent.study.jobs import read_series

    make_job(tmp_path, 0, 0.5)
    with (tmp_path / SCALARS_CSV).open("a") as file:
        file.write("960,eval/radius_er")  # a run killed mid-write
    assert read_series(tmp_path, {"eval/radius_error", "train/episodes"}) == {
        "eval/radius_error": [(320, 320.5), (640, 640.5)],
        "train/episodes": [],
    }
    assert read_series(tmp_path / "missing", {"eval/radius_error"}) == {"eval/radius_error": []}
