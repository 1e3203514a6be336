"""The default config learns to circle: a real training run against a measured budget."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from circle_agent.run.trainer import train
from tests.conftest import compose_config

pytestmark = pytest.mark.slow  # a real training run to circling

SEED = 0
FRAME_BUDGET = 150_000
"""Seed 0 of the default config (5-step returns) first circles after 40,192 frames on the
Intel Xeon of BENCHMARKS.md and after 45,056 on an AMD EPYC (2026-12-17, the same code):
frames are deterministic on one CPU, not across CPUs. Seeds 0-9 need 40k-75k there (30k-135k
on the AMD EPYC), and seed 0 is among the quickest, which keeps CI short; the run stops 2,560
frames after that evaluation (``eval.overlap_frames``), which it reports at its frame. The
budget leaves room for the floating-point differences of another CPU."""

RECORDED_CPU = "AMD EPYC"
RECORDED = {"first_circling_frames": 45_056, "radius_error": 0.1438927, "laps": 2.4567513}
"""Seed 0's first circling evaluation on the AMD EPYC, recorded before the training loop
became hooks (commit 0d8bb7c, the convergence study's ``default/seed0``): the refactor
must give it bit for bit. On another CPU the floats differ and only the budget is checked."""


def cpu_model() -> str:
    for line in (
        Path("/proc/cpuinfo").read_text().splitlines() if Path("/proc/cpuinfo").exists() else []
    ):
        if line.startswith("model name"):
            return line.partition(":")[2].strip()
    return ""


def test_default_config_reaches_circling_within_the_budget(tmp_path):
    cfg = compose_config(
        [
            f"seed={SEED}",
            f"collector.total_frames={FRAME_BUDGET}",
            "train.stop_when=circling",
            "train.progress_bar=false",
            "logger=none",
        ]
    )
    summary = train(cfg, tmp_path)
    assert summary["first_circling_frames"] is not None, json.dumps(summary["final_eval"])
    assert summary["first_circling_frames"] <= FRAME_BUDGET
    # Stopped at the first batch ``eval.overlap_frames`` after the forked evaluation's frame.
    overshoot = summary["frames"] - summary["first_circling_frames"]
    assert cfg.eval.overlap_frames <= overshoot < cfg.eval.overlap_frames + 256
    final = summary["final_eval"]
    assert final["circling"] and final["radius_error"] <= 0.25 and final["laps"] >= 1
    if cpu_model() == RECORDED_CPU:  # the same seed, the same numbers, whatever the code's shape
        assert summary["first_circling_frames"] == RECORDED["first_circling_frames"]
        assert final["radius_error"] == pytest.approx(RECORDED["radius_error"], abs=1e-7)
        assert final["laps"] == pytest.approx(RECORDED["laps"], abs=1e-7)
    assert (tmp_path / "checkpoints" / "best.pt").is_file()
    # Episodes per robot, as the study and the dashboard read them: by frame f each of
    # the 32 robots finished at least f / 32 / 500 - 1 (episodes of 500 steps or fewer).
    per_robot = summary["first_circling_frames"] / cfg.env.num_robots / cfg.env.max_steps
    assert per_robot - 1 <= summary["first_circling_episodes"] < 10 * per_robot
    assert summary["first_circling_episodes"] <= summary["episodes"] / cfg.env.num_robots
