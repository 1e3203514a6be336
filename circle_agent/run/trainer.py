"""The training run: :class:`Trainer` builds a run's components and drives DQN's loop.

A run writes into its run dir: the offline wandb run (or CSV logs),
``checkpoints/`` (periodic, ``latest.pt``, ``best.pt`` with the picture of
each evaluation), ``figures/``, ``scalars.csv`` and ``summary.json``.

The loop (:meth:`Trainer.run`) is the algorithm: collect a batch with the epsilon-greedy
policy, store its (n-step) transitions, take ``optim.updates_per_batch`` gradient steps on
replayed batches, give the collector the new weights. Everything else hangs on the
run's hooks (``run/hooks.py``), called at named points: the greedy evaluations, the
scalar log, the periodic checkpoints, the figures, the terminal bar, the stop on success
and the learning-rate schedule. SIGINT and SIGTERM end the loop after the current batch
with a checkpoint. A checkpoint or summary that cannot be written raises
:class:`~circle_agent.run.storage.StorageError`; the files saved before stay whole.
"""

from __future__ import annotations

import contextlib
import json
import signal
import sys
import time
from pathlib import Path
from typing import Any, ClassVar

import torch
from omegaconf import DictConfig
from tensordict import TensorDictBase

from circle_agent.dqn.collector import collected_frames, make_collector, sync_weights
from circle_agent.dqn.exploration import follow_collected_epsilon
from circle_agent.dqn.replay_buffer import store
from circle_agent.reporting.run_figures import RunFigures
from circle_agent.run.build import build_learner, seed_everything
from circle_agent.run.checkpoint import (
    CHECKPOINT_DIR,
    CheckpointHook,
    RunCheckpoints,
    training_checkpoint,
)
from circle_agent.run.config import to_container
from circle_agent.run.evaluations import Evaluations
from circle_agent.run.forked_evaluation import overlap_frames
from circle_agent.run.hooks import (
    FigureHook,
    Hooks,
    LearningRateSchedule,
    ProgressBar,
    RunMemory,
    StopOnSuccess,
)
from circle_agent.run.lock import RunDirLock
from circle_agent.run.loggers import RunLog, make_logger
from circle_agent.run.process_clock import process_age_s
from circle_agent.run.progress import EvaluationHistory, Progress, RunState, StopRequest
from circle_agent.run.startup import collection_resumed
from circle_agent.run.storage import write_text
from circle_agent.run.summary import SUMMARY_JSON, run_summary


class NonFiniteError(RuntimeError):
    """The loss, a gradient or a Q-value became NaN or infinite."""


class Trainer:
    """One training run into ``run_dir``: its components, its hooks and the loop."""

    _started: ClassVar[bool] = False
    """Whether a run has been built in this process before (a sweep's later jobs)."""

    def __init__(self, cfg: DictConfig, run_dir: Path, run_name: str, resume: bool = False):
        # Wall clock counts from here: building the env, logger and collector
        # (a worker process for collector=async) is part of a run's time.
        started = time.perf_counter()
        self.process_at_start_s = process_age_s()
        """How long this process had run when the run's clock started (its imports)."""
        self.run_dir = Path(run_dir)
        self.num_threads = cfg.train.num_threads
        torch.set_num_threads(self.num_threads)
        seed_everything(cfg.seed)
        learner = build_learner(cfg)
        self.task, self.agent, self.exploration = learner.task, learner.agent, learner.exploration
        self.policy, self.buffer, self.n_step = learner.policy, learner.buffer, learner.n_step
        self.learning_starts = cfg.collector.init_random_frames
        self.updates_per_batch = cfg.optim.updates_per_batch
        saved: dict[str, Any] = {}
        self.checkpoint = training_checkpoint(
            self.agent,
            self.exploration,
            saved,
            to_container(cfg),
            self.buffer if cfg.checkpoint.replay_buffer else None,
        )
        self.folder = RunCheckpoints(self.run_dir, keep=cfg.checkpoint.keep)
        progress, history = Progress(), EvaluationHistory()
        self.resumed_from: Path | None = None
        if resume:  # the newest readable checkpoint: the run continues from its frames
            self.resumed_from, progress, history = self.folder.restore(self.checkpoint, saved)
        self.checkpoints = CheckpointHook(
            self.folder, self.checkpoint, cfg.checkpoint.interval, progress.frames
        )
        self.figures = RunFigures(
            self.task, cfg.figures, self.run_dir, progress.frames if resume else None
        )
        budget = collected_frames(cfg.collector)
        if progress.frames >= budget:
            raise ValueError(
                f"{self.run_dir}: {progress.frames} frames already, nothing left of "
                f"the {cfg.collector.total_frames}-frame budget"
            )
        self.state = RunState(
            progress, history, budget, self.task.num_envs, saved, started - progress.wall_time_s
        )
        # Before the first fork: the worker and the forked evaluations inherit a heap
        # that their collections leave alone (run/startup.py).
        collection_resumed()
        # Started first: a worker process (collector=async) builds its env while this
        # process builds the rest (the logger's import of wandb takes seconds).
        self.collector = make_collector(
            cfg.collector,
            self.task.make_env,
            self.policy,
            cfg.seed,
            total_frames=budget - progress.frames,
            start_frames=progress.frames,
        )
        try:
            self.hooks = self._hooks(cfg, run_name)
        except BaseException:
            self.collector.shutdown()  # its worker would wait for batches nobody takes
            raise
        self.startup_s = time.perf_counter() - started
        """Seconds spent building the run before its first batch (part of ``wall_time_s``)."""
        self.first_batch_s: float | None = None
        """Seconds from the process's start (imports included) to its first batch; only
        for the process's first run (a sweep's later jobs started with the sweep)."""
        self._first_of_process = not Trainer._started
        Trainer._started = True

    def _hooks(self, cfg: DictConfig, run_name: str) -> Hooks:
        """The run's hooks, in the order the loop calls them (built after the collector;
        the logger last, once everything it could fail on is built)."""
        # The network whose greedy policy is evaluated and drawn (optim.ema: the average).
        state, task, q_network = self.state, self.task, self.agent.policy_network
        log = RunLog(None, self.run_dir, self.folder, state, self.epsilon)
        stops_on_success = cfg.train.stop_when.name != "never"
        figures = self.figures
        self.evaluations = Evaluations(
            task,
            q_network,
            cfg.eval.interval,
            overlap_frames(cfg),
            state,
            self.checkpoints,
            log,
            figures,
            stops_on_success,
        )
        # A multirun's later job restarts this process's peak: the figure is the job's.
        self.memory = RunMemory(self.collector, restart=Trainer._started)
        hooks = Hooks(
            [
                self.evaluations,
                log,
                self.checkpoints,
                FigureHook(figures, q_network, self.epsilon, task.num_envs, log.images, log.video),
                ProgressBar(state.budget, state.progress.frames, cfg.train.progress_bar,
                            self.epsilon),
                StopOnSuccess(stops_on_success),
                self.memory,
                LearningRateSchedule(self.agent),
            ]
        )
        with contextlib.ExitStack() as on_failure:  # the evaluator and the bar are closed
            on_failure.callback(hooks.close)
            log.attach(
                make_logger(
                    cfg.logger,
                    self.run_dir,
                    run_name,
                    run_id=state.progress.logger_run_id,
                    config=to_container(cfg),
                )
            )
            on_failure.pop_all()
        return hooks

    def epsilon(self) -> float:
        return float(self.exploration.eps)

    # ------------------------------------------------------------ the loop

    def run(self) -> dict[str, Any]:
        state, hooks, times = self.state, self.hooks, self.state.times
        stopped_by: int | None = None
        loop_started = time.perf_counter()
        try:
            with StopRequest() as stop:
                waited = time.perf_counter()
                for data in self.collector:  # collect
                    times.add("collection_wait", time.perf_counter() - waited)
                    self._count(data)
                    hooks.after_collect(state, data)
                    with times("storing"):  # store
                        store(self.buffer, data, self.n_step)
                    self.exploration.step(data.numel())
                    if self._learning(state.progress.frames):  # update
                        hooks.before_updates(state)
                        with times("updates"):
                            self._update()
                    sync_weights(self.collector)  # sync the collector's policy
                    hooks.after_batch(state)
                    if stop.signal is not None:
                        stopped_by = stop.signal
                        break
                    if hooks.stop_requested(state):
                        break
                    waited = time.perf_counter()
            with times("end"):
                self.save_checkpoint()
                hooks.at_end(state)
        finally:
            try:
                hooks.close()
            finally:
                self.collector.shutdown()
                # torchrl's multi-process collectors add their workers' threads back
                # to this process on shutdown; the next job of a sweep gets train.num_threads.
                torch.set_num_threads(self.num_threads)
        times.add("other", time.perf_counter() - loop_started - sum(times.seconds.values()))
        return self._finish(stopped_by)

    def _count(self, data: TensorDictBase) -> None:
        """The batch in the progress and the running means; the epsilon it was collected
        with, for the exploration schedule."""
        progress, stats = self.state.progress, self.state.stats
        if self._first_of_process and self.first_batch_s is None:
            self.first_batch_s = process_age_s()
        self.state.batch_frames = frames = data.numel()
        progress.frames += frames
        done = data["next", "done"]
        progress.episodes += int(done.sum())
        stats.add("train/episode_return", data["next", "episode_reward"][done])
        stats.add("train/episode_length", data["next", "step_count"][done])
        if "chosen_action_value" in data:
            q_values = data["chosen_action_value"]
            if not torch.isfinite(q_values).all():
                self._on_non_finite("a Q-value")
            stats.add("train/q_value", q_values)
        follow_collected_epsilon(self.exploration, data)

    def _learning(self, frames: int) -> bool:
        """Whether the gradient steps have started: after ``collector.init_random_frames``,
        once the buffer holds a transition (n-step windows fill before they store, and a
        resumed run starts with an empty buffer)."""
        return frames >= self.learning_starts and len(self.buffer) > 0

    def _update(self) -> None:
        """``optim.updates_per_batch`` gradient steps on replayed batches."""
        progress, stats = self.state.progress, self.state.stats
        for loss in self.agent.learn(self.buffer, self.updates_per_batch, self._on_non_finite):
            stats.add("train/q_loss", loss)
            progress.updates += 1

    def save_checkpoint(self) -> Path:
        """``step-<frames>.pt`` of the run as it stands, an evaluation still out taken in."""
        self.evaluations.take_in()
        return self.checkpoints.save_step(self.state)

    def _on_non_finite(self, what: str) -> None:
        """Save the last good state (the bad step was not applied) and stop."""
        path = self.save_checkpoint()
        raise NonFiniteError(
            f"{what} is NaN or infinite at {self.state.progress.frames} frames; "
            f"the last good state is in {path}"
        )

    def _finish(self, stopped_by: int | None) -> dict[str, Any]:
        """``summary.json``; after a stop signal, how to go on, and the signal's exit."""
        state = self.state
        summary = run_summary(
            state.progress,
            state.history,
            state.last_eval,
            state.held_out,
            startup_s=self.startup_s,
            times=state.times,
            first_batch_s=self.first_batch_s,
            process_at_start_s=self.process_at_start_s if self._first_of_process else None,
            resumed_from=self.resumed_from,
            resident_mb=self.memory.resident_mb,
            worker_peak_mb=self.memory.worker_peak_mb,
            evaluation_peak_mb=self.evaluations.child_peak_mb,
        )
        write_text(self.run_dir / SUMMARY_JSON, json.dumps(summary, indent=2) + "\n")
        if stopped_by is not None:
            name = signal.Signals(stopped_by).name
            print(
                f"stopped by {name} at {state.progress.frames} frames; checkpoint in "
                f"{self.run_dir / CHECKPOINT_DIR}; continue with: "
                f"python -m circle_agent.train resume={self.run_dir}",
                file=sys.stderr,
            )
            raise SystemExit(128 + stopped_by)
        return summary


def train(
    cfg: DictConfig, run_dir: Path, run_name: str = "circle_agent", resume: bool = False
) -> dict[str, Any]:
    """Run (or, with ``resume``, continue) one training job; returns the summary.

    The run dir is locked for the job (``run/lock.py``): a second trainer on it
    raises :class:`~circle_agent.run.lock.RunDirLocked`.
    """
    with RunDirLock(run_dir):
        return Trainer(cfg, run_dir, run_name, resume=resume).run()
