"""The training run: ``Trainer`` builds the components from the config and drives the loop.

A run writes into its run dir: the offline wandb run (or CSV logs),
``checkpoints/`` (periodic, ``latest.pt``, ``best.pt`` with the picture of
each evaluation), ``figures/``, ``scalars.csv`` and ``summary.json``.

The loop: collect a batch with the epsilon-greedy policy, store its
transitions, take ``optim.updates_per_batch`` gradient steps on replayed
batches, evaluate greedily every ``eval.interval`` frames (by default in a forked copy of
the run while training goes on: ``run/forked_evaluation.py``), log, checkpoint.
SIGINT and SIGTERM end the loop after the current batch with a checkpoint.
A checkpoint or summary that cannot be written raises
:class:`~circle_agent.run.storage.StorageError`; the files saved before stay whole.
"""

from __future__ import annotations

import json
import signal
import sys
import time
from dataclasses import asdict
from pathlib import Path
from typing import Any, ClassVar

import torch
from omegaconf import DictConfig
from tensordict import TensorDictBase

from circle_agent.dqn.collector import collected_frames, make_collector, sync_weights
from circle_agent.dqn.exploration import follow_collected_epsilon, make_exploration_policy
from circle_agent.dqn.replay_buffer import replay_batches, store, update_priorities
from circle_agent.reporting.run_figures import RunFigures
from circle_agent.run.build import (
    build_agent,
    build_exploration,
    build_n_step,
    build_replay_buffer,
    seed_everything,
)
from circle_agent.run.checkpoint import (
    CHECKPOINT_DIR,
    RunCheckpoints,
    training_checkpoint,
)
from circle_agent.run.config import to_container
from circle_agent.run.evaluation import EvaluationHistory
from circle_agent.run.lock import RunDirLock
from circle_agent.run.loggers import (
    close_logger,
    log_images,
    log_scalars,
    log_video,
    make_logger,
    run_id,
)
from circle_agent.run.memory import resident_tree_mb
from circle_agent.run.process_clock import process_age_s
from circle_agent.run.progress import (
    PhaseTimes,
    Progress,
    ProgressBar,
    StopRequest,
    TrainingStats,
)
from circle_agent.run.run_evaluations import RunEvaluations
from circle_agent.run.storage import write_text
from circle_agent.run.summary import SUMMARY_JSON, run_summary
from circle_agent.tasks.registry import make_task

LOG_INTERVAL_FRAMES = 1_000
"""Training scalars are averaged and logged about this often."""


class NonFiniteError(RuntimeError):
    """The loss, a gradient or a Q-value became NaN or infinite."""


class Trainer(RunEvaluations):
    """One training run into ``run_dir``: the components and the loop that drives them
    (its evaluations: :class:`~circle_agent.run.run_evaluations.RunEvaluations`)."""

    _started: ClassVar[bool] = False
    """Whether a run has been built in this process before (a sweep's later jobs)."""

    def __init__(self, cfg: DictConfig, run_dir: Path, run_name: str, resume: bool = False):
        # Wall clock counts from here: building the env, logger and collector
        # (a worker process for collector=async) is part of a run's time.
        started = time.perf_counter()
        self.cfg, self.run_dir = cfg, Path(run_dir)
        torch.set_num_threads(cfg.train.num_threads)
        seed_everything(cfg.seed)
        self.task = task = make_task(cfg)
        self.agent = build_agent(cfg, task)
        self.exploration = build_exploration(cfg, task)
        self.policy = make_exploration_policy(self.agent.q_network, self.exploration)
        self.buffer = build_replay_buffer(cfg, task)
        self.n_step = build_n_step(cfg)
        self.progress = Progress()
        self._progress_state: dict[str, Any] = {}
        self.checkpoint = training_checkpoint(
            self.agent,
            self.exploration,
            self._progress_state,
            to_container(cfg),
            self.buffer if cfg.checkpoint.replay_buffer else None,
        )
        self.checkpoints = RunCheckpoints(self.run_dir, keep=cfg.checkpoint.keep)
        self.history = EvaluationHistory()
        self.resumed_from = self._restore() if resume else None
        self.budget = collected_frames(cfg.collector)
        """Frames the run ends at: ``collector.total_frames`` in whole batches."""
        if self.progress.frames >= self.budget:
            raise ValueError(
                f"{self.run_dir}: {self.progress.frames} frames already, nothing left of "
                f"the {cfg.collector.total_frames}-frame budget"
            )
        # Started first: a worker process (collector=async) builds its env while this
        # process builds the rest (the logger's import of wandb takes seconds).
        self.collector = make_collector(
            cfg.collector,
            task.make_env,
            self.policy,
            cfg.seed,
            total_frames=self.budget - self.progress.frames,
            start_frames=self.progress.frames,
        )
        try:
            self._build_the_rest(run_name, resume)
        except BaseException:
            self.collector.shutdown()  # its worker would wait for batches nobody takes
            raise
        self._start = started - self.progress.wall_time_s
        self.startup_s = time.perf_counter() - started
        """Seconds spent building the run before its first batch (part of ``wall_time_s``)."""
        self.first_batch_s: float | None = None
        """Seconds from the process's start (imports included) to its first batch; only
        for the process's first run (a sweep's later jobs started with the sweep)."""
        self.resident_mb: float | None = None
        """Memory of this process and the ones it started at the run's end, shared pages once."""
        self._first_of_process = not Trainer._started
        Trainer._started = True

    def _build_the_rest(self, run_name: str, resume: bool) -> None:
        """What a run builds after its collector: figures, evaluator, logger."""
        cfg, task = self.cfg, self.task
        self.figures = RunFigures(
            task, cfg.figures, self.run_dir, self.progress.frames if resume else None
        )
        self.stats = TrainingStats()
        self.times = PhaseTimes()
        self._init_evaluations()
        self.logger = make_logger(
            cfg.logger,
            self.run_dir,
            run_name,
            run_id=self.progress.logger_run_id,
            config=to_container(cfg),
        )
        self.progress.logger_run_id = run_id(self.logger)

    # ------------------------------------------------------------ checkpoints

    def _restore(self) -> Path:
        """Load the newest readable checkpoint; the run continues from its frames."""
        components = [name for name in self.checkpoint.components if name != "config"]
        path = self.checkpoints.load_newest(self.checkpoint, components)
        self.progress = Progress(**self._progress_state)
        self.progress.last_logged_frames = max(
            self.progress.last_logged_frames, self.checkpoints.last_logged()
        )
        self.history.load_state_dict(self.progress.history)
        return path

    def _sync_progress(self) -> None:
        self.progress.wall_time_s = time.perf_counter() - self._start
        self.progress.history = self.history.state_dict()
        self._progress_state.clear()
        self._progress_state.update(asdict(self.progress))

    def save_step_checkpoint(self) -> Path:
        self._take_in_pending()
        self._sync_progress()
        return self.checkpoints.save_step(self.checkpoint, self.progress.frames)

    # ------------------------------------------------------------ the loop

    def run(self) -> dict[str, Any]:
        cfg = self.cfg
        next_eval = _next_multiple(self.progress.frames, cfg.eval.interval)
        next_checkpoint = _next_multiple(self.progress.frames, cfg.checkpoint.interval)
        next_log = self.progress.frames + LOG_INTERVAL_FRAMES
        progress_bar = ProgressBar(self.budget, self.progress.frames, cfg.train.progress_bar)
        stopped_by: int | None = None
        times, loop_started = self.times, time.perf_counter()
        try:
            with StopRequest() as stop:
                waited = time.perf_counter()
                for data in self.collector:
                    times.add("collection_wait", time.perf_counter() - waited)
                    if self._first_of_process and self.first_batch_s is None:
                        self.first_batch_s = process_age_s()
                    self._learn_from(data)
                    final = self.progress.frames >= self.budget
                    eval_due = self.progress.frames >= next_eval or final
                    if self.pending and (eval_due or self.progress.frames >= self.pending.due):
                        self._take_in_pending()
                    metrics: dict[str, float] = {}
                    # A forked evaluation's success, taken in now, ends the run at this batch.
                    evaluated = eval_due and not self._succeeded()
                    checkpoint_due = self.progress.frames >= next_checkpoint and not final
                    if checkpoint_due:
                        next_checkpoint = _next_multiple(
                            self.progress.frames, cfg.checkpoint.interval
                        )
                    if evaluated:
                        next_eval = _next_multiple(self.progress.frames, cfg.eval.interval)
                        metrics = self._evaluation(final, checkpoint_due)
                        # A forked evaluation writes the checkpoint due at its frame.
                        checkpoint_due = checkpoint_due and self.pending is None
                    if self.progress.frames >= next_log or evaluated:
                        next_log = self.progress.frames + LOG_INTERVAL_FRAMES
                        with times("logging"):
                            self._log(metrics)
                    if checkpoint_due:
                        with times("checkpoints"):
                            self.save_step_checkpoint()
                    with times("figures"):
                        self._draw(
                            self.figures.policy_maps_due(
                                self.agent.q_network, self._episodes_per_robot()
                            )
                        )
                    self._show(progress_bar, data.numel())
                    if stop.signal is not None:
                        stopped_by = stop.signal
                        break
                    if self._succeeded():
                        break
                    waited = time.perf_counter()
            with times("end"):  # the last checkpoint, held-out goals, the final figures
                self.save_step_checkpoint()
                self.held_out = self._evaluate_held_out()
                self._draw(self.figures.final(self.agent.q_network, self.last_eval))
                if self.figures.video is not None:
                    log_video(self.logger, "eval/rollout", self.figures.video, self.progress.frames)
            # The replay buffer at its fullest, the worker still running.
            self.resident_mb = resident_tree_mb()
        finally:
            if self.pending is not None:  # the run is failing: let the child finish
                self.pending.wait()
            progress_bar.close()
            self.collector.shutdown()
            # torchrl's multi-process collectors add their workers' threads back
            # to this process on shutdown; the next job of a sweep gets train.num_threads.
            torch.set_num_threads(cfg.train.num_threads)
            self.evaluator.close()
            close_logger(self.logger)
        times.add("other", time.perf_counter() - loop_started - sum(times.seconds.values()))
        summary = run_summary(
            self.progress,
            self.history,
            self.last_eval,
            self.held_out,
            startup_s=self.startup_s,
            times=times,
            first_batch_s=self.first_batch_s,
            resumed_from=self.resumed_from,
            resident_mb=self.resident_mb,
        )
        write_text(self.run_dir / SUMMARY_JSON, json.dumps(summary, indent=2) + "\n")
        if stopped_by is not None:
            name = signal.Signals(stopped_by).name
            print(
                f"stopped by {name} at {self.progress.frames} frames; checkpoint in "
                f"{self.run_dir / CHECKPOINT_DIR}; continue with: "
                f"python -m circle_agent.train resume={self.run_dir}",
                file=sys.stderr,
            )
            raise SystemExit(128 + stopped_by)
        return summary

    def _learn_from(self, data: TensorDictBase) -> None:
        cfg, progress = self.cfg, self.progress
        frames = data.numel()
        progress.frames += frames
        done = data["next", "done"]
        progress.episodes += int(done.sum())
        self.stats.add("train/episode_return", data["next", "episode_reward"][done])
        self.stats.add("train/episode_length", data["next", "step_count"][done])
        if "chosen_action_value" in data:
            q_values = data["chosen_action_value"]
            self._check_finite(q_values, "a Q-value")
            self.stats.add("train/q_value", q_values)
        follow_collected_epsilon(self.exploration, data)
        with self.times("storing"):
            self.figures.record(data, progress.frames, float(self.exploration.eps))
            store(self.buffer, data, self.n_step)
        self.exploration.step(frames)
        # n-step windows fill before they store (a resumed run starts with an empty buffer).
        if progress.frames >= cfg.collector.init_random_frames and len(self.buffer):
            if (lr := self.agent.follow_lr_schedule(progress.frames)) is not None:
                self.stats.add("train/lr", torch.tensor([lr]))
            with self.times("updates"):
                for batch in replay_batches(self.buffer, cfg.optim.updates_per_batch):
                    loss = self.agent.update(batch, on_non_finite=self._on_non_finite)
                    self.stats.add("train/q_loss", loss)
                    update_priorities(self.buffer, batch)
                    progress.updates += 1
        sync_weights(self.collector)

    def _check_finite(self, values: torch.Tensor, what: str) -> None:
        if not torch.isfinite(values).all():
            self._on_non_finite(what)

    def _on_non_finite(self, what: str) -> None:
        """Save the last good state (the bad step was not applied) and stop."""
        path = self.save_step_checkpoint()
        raise NonFiniteError(
            f"{what} is NaN or infinite at {self.progress.frames} frames; "
            f"the last good state is in {path}"
        )

    def _log(self, metrics: dict[str, float]) -> None:
        progress = self.progress
        elapsed = time.perf_counter() - self._start
        metrics.update(self.stats.pop_means())
        metrics["train/epsilon"] = float(self.exploration.eps)
        metrics["train/updates"] = progress.updates
        metrics["train/episodes"] = progress.episodes
        metrics["time/fps"] = progress.frames / max(elapsed, 1e-9)
        metrics["time/elapsed_s"] = elapsed
        if self.pending is not None:  # its line (the first held) gets the evaluation
            self._held_logs.append((progress.frames, metrics))
        else:
            self._write_log(progress.frames, metrics)

    def _write_log(self, frames: int, metrics: dict[str, float]) -> None:
        # After a resume, frames up to the last logged step are collected again:
        # their scalars are not logged twice.
        if frames > self.progress.last_logged_frames:
            log_scalars(self.logger, self.run_dir, frames, metrics)
            self.progress.last_logged_frames = frames
            self.checkpoints.record_logged(frames)

    def _episodes_per_robot(self) -> int:
        return self.progress.episodes // max(self.task.num_envs, 1)

    def _draw(self, images: dict[str, Path]) -> None:
        if images:
            log_images(self.logger, images, step=self.progress.frames)

    def _show(self, progress_bar: ProgressBar, frames: int) -> None:
        elapsed = time.perf_counter() - self._start
        progress_bar.show(
            frames,
            fps=self.progress.frames / max(elapsed, 1e-9),
            eps=float(self.exploration.eps),
            last_return=self.stats.last.get("train/episode_return", float("nan")),
            evaluation="-" if self.last_eval is None else self.last_eval.metrics.label(),
        )


def _next_multiple(frames: int, interval: int) -> int:
    """The first multiple of ``interval`` above ``frames``."""
    return (frames // interval + 1) * interval


def train(
    cfg: DictConfig, run_dir: Path, run_name: str = "circle_agent", resume: bool = False
) -> dict[str, Any]:
    """Run (or, with ``resume``, continue) one training job; returns the summary.

    The run dir is locked for the job (``run/lock.py``): a second trainer on it
    raises :class:`~circle_agent.run.lock.RunDirLocked`.
    """
    with RunDirLock(run_dir):
        return Trainer(cfg, run_dir, run_name, resume=resume).run()
