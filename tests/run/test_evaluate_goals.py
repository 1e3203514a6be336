"""Run-time goals: ``python -m circle_agent.evaluate`` about a commanded circle, and a
goal switch mid-rollout, on a tiny goal-conditioned run trained with hindsight replay."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from tests.conftest import REPO_ROOT, TINY_RUN, run_module

EVAL = ["eval.steps=60", "eval.window_start=20"]


@pytest.fixture(scope="module")
def goal_run(tmp_path_factory) -> Path:
    run_dir = tmp_path_factory.mktemp("goal_run") / "job"
    args = [*TINY_RUN, "goal=random", "reward=sparse_band", "replay_buffer=her", "loss.n_steps=1",
            "logger=none"]
    result = run_module("circle_agent.train", [*args, f"hydra.run.dir={run_dir}"], REPO_ROOT)
    assert result.returncode == 0, result.stderr[-3000:]
    return run_dir


def evaluate(run_dir: Path, *overrides: str) -> tuple[dict, np.ndarray]:
    result = run_module(
        "circle_agent.evaluate", [f"checkpoint={run_dir}", *EVAL, *overrides], REPO_ROOT
    )
    assert result.returncode == 0, result.stderr[-3000:]
    csv = run_dir / "checkpoints" / "eval_trajectory.csv"
    assert csv.read_text().splitlines()[0] == "x,y"
    assert (run_dir / "checkpoints" / "eval_trajectory.png").is_file()
    return json.loads(result.stdout.strip().splitlines()[-1]), np.loadtxt(
        csv, delimiter=",", skiprows=1
    )


def test_evaluate_measures_about_the_commanded_circle(goal_run):
    metrics, path = evaluate(goal_run, "goal.radius=2", "goal.center=[1,-1]")
    assert path.shape == (metrics["steps"] + 1, 2)
    np.testing.assert_allclose(path[0], [0.0, 0.0], atol=1e-9)  # the evaluation start
    window = path[1:][20:]
    error = np.abs(np.linalg.norm(window - [1.0, -1.0], axis=1) - 2.0).mean()
    assert metrics["radius_error"] == pytest.approx(error, abs=1e-6)
    about_origin, _ = evaluate(goal_run)
    assert about_origin["radius_error"] != pytest.approx(metrics["radius_error"], abs=1e-3)


def test_a_goal_switch_changes_the_circle_measured_from_that_step(goal_run):
    switch = "eval.goal_switch={step: 30, radius: 1.5, center: [2, 2]}"
    metrics, path = evaluate(goal_run, "goal.radius=3", switch)
    reached = path[1:]
    steps = np.arange(1, len(path))  # state t + 1 is reached after the action of step t
    centre = np.where((steps > 30)[:, None], [2.0, 2.0], [0.0, 0.0])
    radius = np.where(steps > 30, 1.5, 3.0)
    error = np.abs(np.linalg.norm(reached - centre, axis=1) - radius)[20:].mean()
    assert metrics["radius_error"] == pytest.approx(error, abs=1e-6)


def test_a_goal_switch_after_the_rollout_is_refused(goal_run):
    result = run_module(
        "circle_agent.evaluate",
        [f"checkpoint={goal_run}", *EVAL, "eval.goal_switch={step: 60, radius: 1.5}"],
        REPO_ROOT,
    )
    assert result.returncode == 2
    assert "eval.goal_switch.step" in result.stderr and len(result.stderr.splitlines()) == 1
