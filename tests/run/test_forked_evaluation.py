"""``eval.overlap_frames``: evaluations in a forked copy of the run, beside training, give
the files and numbers of evaluations between batches."""

from __future__ import annotations

import csv
import os
from pathlib import Path

import pytest
import torch

from circle_agent.run.checkpoint import CheckpointHook
from circle_agent.run.checkpoint_reader import load_policy, read_progress
from circle_agent.run.forked_evaluation import ForkedEvaluation
from circle_agent.run.storage import StorageError
from circle_agent.run.trainer import train
from circle_agent.tasks.turtlebot.task import MujocoEvaluator
from tests.conftest import TINY_RUN, compose_config

RUN = [
    *TINY_RUN,
    "collector.total_frames=1280",
    "eval.interval=256",
    "checkpoint.interval=512",  # every other evaluation writes a periodic checkpoint
    "logger=wandb",  # the logger whose threads and import hooks a fork must not touch
]
OVERLAP = 96  # three 32-frame batches of training beside each evaluation
ALWAYS_CIRCLING = ["eval.circling_max_radius_error=100", "eval.circling_min_laps=0"]


def run(tmp_path: Path, name: str, overlap: int | None, extra: tuple[str, ...] = ()) -> dict:
    overlap_key = "null" if overlap is None else str(overlap)
    cfg = compose_config([*RUN, f"eval.overlap_frames={overlap_key}", *extra])
    return train(cfg, tmp_path / name)


def scalars(run_dir: Path) -> list[dict[str, str]]:
    """``scalars.csv`` without the wall-clock scalars."""
    with (run_dir / "scalars.csv").open() as file:
        return [row for row in csv.DictReader(file) if not row["name"].startswith("time/")]


def checkpoint_contents(path: Path) -> tuple[dict, dict[str, torch.Tensor]]:
    progress = read_progress(path)
    progress.pop("wall_time_s")
    progress.pop("first_success_wall_time_s")
    progress.pop("logger_run_id")  # each run its own wandb run
    return progress, load_policy(path)[0].state_dict()


def test_forked_evaluations_write_what_evaluations_between_batches_write(tmp_path):
    between = run(tmp_path, "between", None)
    forked = run(tmp_path, "forked", OVERLAP)
    for key in (
        "frames",
        "updates",
        "episodes",
        "evaluations",
        "first_circling_frames",
        "first_circling_episodes",
        "circling_rate",
        "final_eval",
        "final_score",
    ):
        assert forked[key] == between[key], key
    assert between["evaluations"] == 1280 // 256
    assert scalars(tmp_path / "forked") == scalars(tmp_path / "between")
    names = sorted(p.name for p in (tmp_path / "between" / "checkpoints").glob("*.p*"))
    assert "latest.pt" in names and "best.pt" in names and "step-0000000512.pt" in names
    assert names == sorted(p.name for p in (tmp_path / "forked" / "checkpoints").glob("*.p*"))
    for name in names:
        if name.endswith(".pt"):
            (progress_a, weights_a), (progress_b, weights_b) = (
                checkpoint_contents(tmp_path / which / "checkpoints" / name)
                for which in ("between", "forked")
            )
            assert progress_b == progress_a, name
            assert weights_b.keys() == weights_a.keys()
            assert all(torch.equal(weights_b[k], weights_a[k]) for k in weights_a), name
    assert "evaluation_wait" in forked["time_split_s"]


def test_a_run_stopping_at_success_stops_overlap_frames_after_it(tmp_path):
    stop = ("train.stop_when=circling", *ALWAYS_CIRCLING)
    between = run(tmp_path, "between", None, stop)
    forked = run(tmp_path, "forked", OVERLAP, stop)
    assert between["first_circling_frames"] == forked["first_circling_frames"] == 256
    assert between["frames"] == 256
    assert forked["frames"] == 256 + OVERLAP  # the first batch at or past 256 + 96 frames
    assert forked["final_eval"] == between["final_eval"]


def test_a_success_taken_in_at_the_next_evaluation_ends_the_run_there(tmp_path):
    """Evaluations more often than ``overlap_frames``: the next evaluation point takes the
    pending success in and the run ends at it, without evaluating again."""
    stop = ("train.stop_when=circling", "eval.interval=64", *ALWAYS_CIRCLING)
    between = run(tmp_path, "between", None, stop)
    forked = run(tmp_path, "forked", OVERLAP, stop)
    assert between["first_circling_frames"] == forked["first_circling_frames"] == 64
    assert (between["frames"], forked["frames"]) == (64, 128)  # 128 < 64 + OVERLAP
    assert between["evaluations"] == forked["evaluations"] == 1
    assert forked["final_eval"] == between["final_eval"]


def test_a_failing_forked_evaluation_fails_the_run(tmp_path, monkeypatch):
    def broken(self, policy, action_values):
        raise ValueError("the rollout broke")

    monkeypatch.setattr(MujocoEvaluator, "__call__", broken)
    with pytest.raises(ValueError, match="the rollout broke") as caught:
        run(tmp_path, "forked", OVERLAP)
    assert any("in the forked evaluation" in note for note in caught.value.__notes__)
    assert not (tmp_path / "forked" / "checkpoints" / "latest.pt").exists()


@pytest.mark.skipif(not hasattr(os, "fork"), reason="forked evaluations need os.fork")
def test_the_result_comes_back_before_the_child_writes_its_files():
    """The child sends ``evaluate``'s value and only then runs ``then``: here ``then``
    waits for the parent, which could not read the result if it came at the exit."""
    gate_read, gate_write = os.pipe()

    def then(value):
        os.read(gate_read, 1)  # blocks until the parent has the result

    child = ForkedEvaluation(lambda: {"error": 0.5}, 1024, 2, 2048, then)
    os.close(gate_read)
    assert child.result() == {"error": 0.5}
    os.write(gate_write, b"x")
    child.finish()
    os.close(gate_write)


@pytest.mark.skipif(not hasattr(os, "fork"), reason="forked evaluations need os.fork")
def test_a_failure_while_the_child_writes_its_files_is_raised_by_finish():
    def then(value):
        raise OSError("the disk is full")

    child = ForkedEvaluation(lambda: 3, 1024, 2, 2048, then)
    assert child.result() == 3
    with pytest.raises(OSError, match="the disk is full") as caught:
        child.finish()
    assert any("in the forked evaluation" in note for note in caught.value.__notes__)


def test_a_forked_evaluation_that_cannot_write_its_checkpoint_fails_the_run(
    tmp_path, monkeypatch
):
    def broken(self, state, is_best, draw):
        raise StorageError(Path("latest.pt"), OSError(28, "No space left on device"))

    monkeypatch.setattr(CheckpointHook, "save_evaluated", broken)
    with pytest.raises(StorageError, match=r"cannot write latest\.pt: No space left") as caught:
        run(tmp_path, "forked", OVERLAP)
    assert any("in the forked evaluation" in note for note in caught.value.__notes__)


@pytest.mark.skipif(not hasattr(os, "fork"), reason="forked evaluations need os.fork")
def test_a_child_whose_result_is_never_read_still_writes_its_files(tmp_path):
    """A failing run leaves the result unread (``wait``); a result larger than the pipe
    must not keep the child from its files."""
    written = tmp_path / "latest.pt"

    def then(value):
        written.write_text("saved")

    child = ForkedEvaluation(lambda: b"x" * (1 << 20), 1024, 2, 2048, then)
    child.wait()
    assert written.read_text() == "saved"
