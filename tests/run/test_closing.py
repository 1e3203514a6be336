"""The closing summary of a training run."""

from __future__ import annotations

from circle_agent.run.closing import closing_summary

SUMMARY = {
    "frames": 50176,
    "wall_time_s": 530.4,
    "first_circling_frames": 50176,
    "first_circling_wall_time_s": 21.25,
    "final_eval": {"return": 10236.7, "radius_error": 0.19144, "circling": True},
}


def test_the_closing_summary_names_the_run_its_result_and_what_to_run_next(tmp_path):
    (tmp_path / "checkpoints").mkdir()
    (tmp_path / "checkpoints" / "best.pt").write_bytes(b"x")
    for stamp in ("20261216_010000", "20261216_020000"):  # a run and its resume
        (tmp_path / "wandb" / f"offline-run-{stamp}-abc123").mkdir(parents=True)
    assert closing_summary(SUMMARY, tmp_path, "wandb").splitlines() == [
        f"run dir: {tmp_path} (50176 frames, 530 s)",
        "first circling: 50176 frames, 21.2 s; final evaluation: "
        "return 10237, radius_error 0.191, circling True",
        f"best checkpoint: {tmp_path / 'checkpoints' / 'best.pt'}",
        f"wandb (offline): wandb sync {tmp_path / 'wandb'}/offline-run-*-abc123",
        f"report: python -m circle_agent.report {tmp_path}",
    ]


def test_without_success_best_pt_or_wandb_the_summary_says_so(tmp_path):
    summary = {**SUMMARY, "first_circling_frames": None, "final_eval": None}
    lines = closing_summary(summary, tmp_path, "csv").splitlines()
    assert lines[1] == "first circling: not reached; final evaluation: -"
    assert lines[2] == "best checkpoint: none"
    assert len(lines) == 4 and not any("wandb" in line for line in lines)
