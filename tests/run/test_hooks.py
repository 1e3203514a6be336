"""Each hook of the training loop on its own, driven by a fake loop (no env, no learner)."""

from __future__ import annotations

import csv
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
import torch

from circle_agent.run.checkpoint import CheckpointHook
from circle_agent.run.evaluations import Evaluations
from circle_agent.run.hooks import (
    FigureHook,
    Hook,
    Hooks,
    LearningRateSchedule,
    ProgressBar,
    StopOnSuccess,
)
from circle_agent.run.loggers import LOG_INTERVAL_FRAMES, RunLog
from circle_agent.run.progress import EvaluationHistory, Progress, RunState
from circle_agent.tasks.evaluation import Evaluation


def make_state(budget: int = 10_000, frames: int = 0) -> RunState:
    import time

    return RunState(
        Progress(frames=frames), EvaluationHistory(), budget, 2, {}, time.perf_counter()
    )


def fake_loop(state: RunState, hooks: Hooks, batch: int = 512) -> list[int]:
    """The trainer's loop without the algorithm: the frames of every batch it ran."""
    seen = []
    while not state.final:
        state.batch_frames = batch
        state.progress.frames += batch
        state.progress.episodes += 1
        state.stats.add("train/q_loss", torch.tensor([1.0, 3.0]))
        hooks.after_collect(state, None)
        hooks.before_updates(state)
        hooks.after_batch(state)
        seen.append(state.progress.frames)
        if hooks.stop_requested(state):
            break
    hooks.at_end(state)
    hooks.close()
    return seen


class Recorder(Hook):
    def __init__(self, name: str, calls: list, stop_at: int | None = None) -> None:
        self.name, self.calls, self.stop_at = name, calls, stop_at

    def after_collect(self, state, data):
        self.calls.append((self.name, "after_collect"))

    def before_updates(self, state):
        self.calls.append((self.name, "before_updates"))

    def after_batch(self, state):
        self.calls.append((self.name, "after_batch"))

    def stop_requested(self, state):
        return self.stop_at is not None and state.progress.frames >= self.stop_at

    def at_end(self, state):
        self.calls.append((self.name, "at_end"))

    def close(self):
        self.calls.append((self.name, "close"))


def test_hooks_are_called_in_order_at_each_point_and_any_can_stop_the_loop():
    calls: list = []
    hooks = Hooks([Recorder("a", calls), Recorder("b", calls, stop_at=1024)])
    assert fake_loop(make_state(), hooks) == [512, 1024]
    per_batch = [(n, p) for p in ("after_collect", "before_updates", "after_batch") for n in "ab"]
    assert calls == per_batch * 2 + [
        ("a", "at_end"),
        ("b", "at_end"),
        ("a", "close"),
        ("b", "close"),
    ]


def test_every_hook_is_closed_when_one_fails_and_the_first_error_is_raised():
    calls: list = []

    class Failing(Hook):
        def __init__(self, message):
            self.message = message

        def close(self):
            raise RuntimeError(self.message)

    hooks = Hooks([Failing("first"), Recorder("a", calls), Failing("second")])
    with pytest.raises(RuntimeError, match="first"):
        hooks.close()
    assert calls == [("a", "close")]


class FakeFolder:
    """What ``RunCheckpoints`` offers the hooks, recorded."""

    def __init__(self, directory: Path) -> None:
        self.directory, self.saved, self.logged = directory, [], []

    def save_step(self, checkpoint, frames):
        self.saved.append(("step", frames, dict(checkpoint)))
        return self.directory / f"step-{frames}.pt"

    def save(self, checkpoint, name, frames):
        self.saved.append((name, frames, dict(checkpoint)))
        return self.directory / name

    def keep_as(self, source, name):
        self.saved.append((name, "kept", source.name))

    def picture(self, name):
        return self.directory / f"{Path(name).stem}_trajectory.png"

    def record_logged(self, frames):
        self.logged.append(frames)


def test_checkpoints_every_interval_never_at_the_budget_and_a_claimed_one_is_not_written(tmp_path):
    state = make_state(budget=10_240)
    folder = FakeFolder(tmp_path)
    hook = CheckpointHook(folder, state.saved, interval=3000)
    fake_loop(state, Hooks([hook]))
    assert [frames for _, frames, _ in folder.saved] == [3072, 6144, 9216]
    # Each save saw the progress as it stood: state.sync() ran first.
    assert [saved["frames"] for *_, saved in folder.saved] == [3072, 6144, 9216]

    state, folder = make_state(budget=10_240), FakeFolder(tmp_path)
    hook = CheckpointHook(folder, state.saved, interval=3000)

    class ClaimsTheFirst(Hook):
        def after_batch(self, state):
            if state.progress.frames == 3072:
                assert hook.due(state) and hook.claim(state) and not hook.due(state)

    fake_loop(state, Hooks([ClaimsTheFirst(), hook]))
    assert [frames for _, frames, _ in folder.saved] == [6144, 9216]


def read_scalars(run_dir: Path) -> list[dict[str, str]]:
    """The logged lines in order, each ``{"step": ..., name: value}`` as strings, ``""``
    for a scalar the line lacks."""
    lines: dict[int, dict[str, str]] = {}
    with (run_dir / "scalars.csv").open() as file:
        for row in csv.DictReader(file):
            lines.setdefault(int(row["step"]), {"step": row["step"]})[row["name"]] = row["value"]
    names = {name for line in lines.values() for name in line}
    return [{name: line.get(name, "") for name in names} for line in lines.values()]


def test_the_log_writes_a_line_per_interval_and_at_evaluations_with_their_scalars(tmp_path):
    state, folder = make_state(budget=4096), FakeFolder(tmp_path)
    log = RunLog(None, tmp_path, folder, state, epsilon=lambda: 0.25)

    class EvaluatesAt(Hook):
        def after_batch(self, state):
            if state.progress.frames == 1536:
                log.evaluated({"eval/return": 7.0})

    fake_loop(state, Hooks([EvaluatesAt(), log]))
    rows = read_scalars(tmp_path)
    assert [int(row["step"]) for row in rows] == [1024, 1536, 2560, 3584]
    assert folder.logged == [1024, 1536, 2560, 3584]
    assert rows[1]["eval/return"] == "7" and rows[0]["eval/return"] == ""
    assert {row["train/q_loss"] for row in rows} == {"2"}  # the mean of its batches
    assert {row["train/epsilon"] for row in rows} == {"0.25"}
    assert LOG_INTERVAL_FRAMES == 1000


def test_held_lines_wait_for_the_evaluation_and_the_first_gets_its_scalars(tmp_path):
    state, folder = make_state(budget=4096), FakeFolder(tmp_path)
    log = RunLog(None, tmp_path, folder, state, epsilon=lambda: 0.5)

    class ForksAt(Hook):
        def after_batch(self, state):
            frames = state.progress.frames
            if frames == 1024:
                log.evaluated({})
                log.hold()
            if frames == 3072:
                assert not (tmp_path / "scalars.csv").exists()  # both lines held
                log.release({"eval/return": 9.0})

    fake_loop(state, Hooks([ForksAt(), log]))
    rows = read_scalars(tmp_path)
    assert [int(row["step"]) for row in rows] == [1024, 2048, 3072, 4096]
    assert [row["eval/return"] for row in rows] == ["9", "", "", ""]


def test_a_resumed_log_does_not_write_the_frames_it_wrote_before(tmp_path):
    state, folder = make_state(budget=3072, frames=0), FakeFolder(tmp_path)
    state.progress.last_logged_frames = 2048
    fake_loop(state, Hooks([RunLog(None, tmp_path, folder, state, epsilon=lambda: 0.0)]))
    assert [int(row["step"]) for row in read_scalars(tmp_path)] == [3072]


@dataclass(frozen=True)
class FakeMetrics:
    SUCCESS = "passing"
    error: float

    @property
    def success(self) -> bool:
        return self.error < 1.0

    @property
    def score(self) -> float:
        return -self.error

    def label(self) -> str:
        return f"err={self.error}"

    def as_dict(self):
        return {"error": self.error, "passing": self.success}


class FakeTask:
    """A task whose k-th evaluation of the run (counted in ``state``) has error
    ``errors[k]``, wherever it runs (a forked child counts in its own copy)."""

    def __init__(self, errors: list[float], state: RunState) -> None:
        self.errors, self.state, self.rollouts, self.figures = list(errors), state, 0, []

    def make_evaluator(self):
        task = self

        class Evaluator:
            def __call__(self, policy, q_values):
                error = task.errors[task.state.progress.evaluations]
                task.rollouts += 1
                return Evaluation(float(-error), FakeMetrics(error), np.zeros((2, 2)))

            def close(self):
                task.closed = True

        return Evaluator()

    def evaluation_figure(self, evaluation, path, policy, title):
        self.figures.append(title)
        Path(path).write_text(title)
        return Path(path)

    def held_out_evaluators(self):
        return {}


class NoFigures:
    def held_out(self, evaluations):
        return {}


def evaluation_hooks(tmp_path, errors, overlap=None, stop=False, budget=8192):
    state = make_state(budget=budget)
    folder = FakeFolder(tmp_path)
    checkpoints = CheckpointHook(folder, state.saved, interval=2500)
    log = RunLog(None, tmp_path, folder, state, epsilon=lambda: 0.1)
    task = FakeTask(errors, state)
    stopper = StopOnSuccess(stop)
    evaluations = Evaluations(
        task, torch.nn.Identity(), 2000, overlap, state, checkpoints, log, NoFigures(), stop
    )
    hooks = Hooks([evaluations, log, checkpoints, stopper])
    return state, hooks, task, folder


def test_evaluations_between_batches_are_counted_saved_drawn_and_logged(tmp_path):
    state, hooks, task, folder = evaluation_hooks(tmp_path, [5.0, 0.5, 2.0, 0.2])
    fake_loop(state, hooks)
    # Due after the batches reaching 2000, 4000, 6000 and 8000 frames (the budget).
    assert task.rollouts == 4 and task.closed
    assert state.progress.evaluations == 4 and state.progress.first_success_frames == 4096
    assert state.history.success_rate == pytest.approx(2 / 3)
    saved = [(name, frames) for name, frames, *_ in folder.saved]
    assert saved == [
        ("latest.pt", 2048),
        ("best.pt", "kept"),  # the first
        ("step", 2560),
        ("latest.pt", 4096),
        ("best.pt", "kept"),  # the first success
        ("step", 5120),
        ("latest.pt", 6144),
        ("step", 7680),
        ("latest.pt", 8192),
        ("best.pt", "kept"),  # a better success
    ]
    assert task.figures[0] == "2048 frames: err=5.0"
    rows = read_scalars(tmp_path)
    assert [int(row["step"]) for row in rows if row["eval/error"]] == [2048, 4096, 6144, 8192]
    assert [row["eval/passing_rate"] for row in rows if row["eval/error"]] == [
        "0",
        "1",
        "0.5",
        "0.66666667",
    ]


def test_a_stop_on_success_ends_the_loop_at_the_first_success(tmp_path):
    state, hooks, task, _ = evaluation_hooks(tmp_path, [5.0, 0.5, 0.2], stop=True)
    assert fake_loop(state, hooks)[-1] == 4096
    assert task.rollouts == 2 and state.last_eval.success


@pytest.mark.skipif(not hasattr(os, "fork"), reason="forked evaluations need os.fork")
def test_a_forked_evaluation_is_taken_in_overlap_frames_later_with_its_checkpoint(tmp_path):
    state, hooks, task, folder = evaluation_hooks(tmp_path, [5.0, 0.5, 0.2, 0.1], overlap=1024)
    fake_loop(state, hooks)
    # Forked at 2048 (taken in early, at 2560, for that frame's checkpoint), 4096 (taken in
    # at 5120, a checkpoint again) and 6144 (at 7168, overlap_frames later).
    # The children rolled out and saved; the parent counted what they sent back.
    assert state.progress.evaluations == 4 and state.progress.first_success_frames == 4096
    assert state.last_eval.metrics.error == 0.1  # at the budget: between batches, here
    assert task.rollouts == 1  # only that one ran in this process
    # Lines of the evaluation frames carry the evaluations' scalars, written in order.
    rows = read_scalars(tmp_path)
    steps = [int(row["step"]) for row in rows]
    assert steps == sorted(steps)
    assert [row["eval/error"] for row in rows if int(row["step"]) in (2048, 4096, 6144)] == [
        "5",
        "0.5",
        "0.2",
    ]
    steps_saved = [frames for name, frames, _ in folder.saved if name == "step"]
    assert steps_saved == [2560, 5120, 7680]  # in the parent: none due at a forked frame


def test_the_lr_schedule_sets_the_rate_for_the_frames_before_the_updates():
    class Agent:
        def __init__(self):
            self.asked = []

        def follow_lr_schedule(self, frames, budget):
            self.asked.append((frames, budget))
            return 1.0 / frames

    agent, state = Agent(), make_state(budget=1536)
    fake_loop(state, Hooks([LearningRateSchedule(agent)]))
    assert agent.asked == [(512, 1536), (1024, 1536), (1536, 1536)]
    assert state.stats.pop_means()["train/lr"] == pytest.approx((1 / 512 + 1 / 1024 + 1 / 1536) / 3)


def test_figures_record_each_batch_draw_policy_maps_and_the_final_figures(tmp_path):
    class Figures:
        video = None

        def __init__(self):
            self.calls = []

        def record(self, data, frames, epsilon):
            self.calls.append(("record", frames, epsilon))

        def policy_maps_due(self, q_network, episodes_per_robot):
            self.calls.append(("maps", episodes_per_robot))
            return {}

        def final(self, q_network, last_eval):
            self.calls.append(("final", last_eval))
            return {}

    figures, state = Figures(), make_state(budget=1024)
    log = RunLog(None, tmp_path, FakeFolder(tmp_path), state, epsilon=lambda: 0.3)
    hook = FigureHook(figures, None, lambda: 0.3, 2, log.images, log.video)
    fake_loop(state, Hooks([hook]))
    # One episode per batch over 2 robots: 0, then 1 finished episode per robot.
    assert figures.calls == [
        ("record", 512, 0.3),
        ("maps", 0),
        ("record", 1024, 0.3),
        ("maps", 1),
        ("final", None),
    ]


def test_the_bar_counts_the_frames_of_each_batch_and_shows_the_run(capsys):
    state = make_state(budget=1536)
    bar = ProgressBar(state.budget, 0, enabled=True, epsilon=lambda: 0.5)
    fake_loop(state, Hooks([bar]))
    assert bar._bar.n == 1536
    shown = capsys.readouterr().err
    assert "1536/1536" in shown and "eps=0.50" in shown and "eval=-" in shown


def test_a_logger_that_cannot_open_closes_the_hooks_built_before_it(tmp_path, monkeypatch):
    from circle_agent.run import trainer
    from tests.conftest import TINY_RUN, compose_config

    closed = []
    monkeypatch.setattr(trainer.Hooks, "close", lambda self: closed.append(len(self.hooks)))

    def refuse(*args, **kwargs):
        raise OSError("no logger here")

    monkeypatch.setattr(trainer, "make_logger", refuse)
    with pytest.raises(OSError, match="no logger here"):
        trainer.Trainer(compose_config([*TINY_RUN, "collector=sync"]), tmp_path, "run")
    assert closed == [8]  # every hook of the run, the evaluations' evaluator and the bar too
