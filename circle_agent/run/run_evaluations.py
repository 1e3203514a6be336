"""A training run's greedy evaluations: between batches or in a forked copy of the run.

:class:`RunEvaluations` is the part of :class:`~circle_agent.run.trainer.Trainer` that
evaluates: every ``eval.interval`` frames (and at the budget's end) a greedy rollout,
counted in the progress and the history, with ``latest.pt``, ``best.pt`` and its picture;
by default in a forked child while training goes on (``eval.overlap_frames``,
``run/forked_evaluation.py``), its log lines held until the result is taken in; and at
the end the held-out goals. It works on the trainer's components (the attributes
annotated below), which the trainer builds, and on four of its methods:
``_sync_progress``, ``save_step_checkpoint``, ``_write_log`` and ``_draw``.
"""

from __future__ import annotations

import shutil
import time
from typing import TYPE_CHECKING, Any

from circle_agent.dqn.network import q_value_net
from circle_agent.run.checkpoint import BEST, LATEST
from circle_agent.run.forked_evaluation import ForkedEvaluation, overlap_frames
from circle_agent.run.progress import eval_metrics

if TYPE_CHECKING:
    from omegaconf import DictConfig
    from torchrl.checkpoint import Checkpoint

    from circle_agent.dqn.agent import Agent
    from circle_agent.reporting.run_figures import RunFigures
    from circle_agent.run.checkpoint import RunCheckpoints
    from circle_agent.run.evaluation import EvaluationHistory
    from circle_agent.run.progress import PhaseTimes, Progress
    from circle_agent.tasks.base import Task
    from circle_agent.tasks.evaluation import Evaluation


class RunEvaluations:
    """Evaluations of a run, mixed into the trainer."""

    cfg: DictConfig
    task: Task
    agent: Agent
    progress: Progress
    history: EvaluationHistory
    checkpoint: Checkpoint
    checkpoints: RunCheckpoints
    figures: RunFigures
    times: PhaseTimes
    _start: float

    def _init_evaluations(self) -> None:
        self.last_eval: Evaluation | None = None
        self.held_out: dict[str, dict[str, Any]] = {}
        self.evaluator = self.task.make_evaluator()
        self.overlap = overlap_frames(self.cfg)
        """Frames of training beside a forked evaluation, or ``None`` (between batches)."""
        self.pending: ForkedEvaluation | None = None
        self._held_logs: list[tuple[int, dict[str, float]]] = []
        """The log lines made while ``pending`` is out; the first is of its frame."""

    def _evaluate(self) -> tuple[Evaluation, float]:
        """A greedy rollout, counted, with ``latest.pt``, ``best.pt`` and its picture;
        the evaluation and the run's wall clock when it ended."""
        q_network = self.agent.q_network
        with self.times("evaluation_rollouts"):
            evaluation = self.evaluator(q_network, q_value_net(q_network))
        progress = self.progress
        wall_time_s = time.perf_counter() - self._start
        is_best = self._count(evaluation, wall_time_s, progress.frames, progress.episodes)
        self._sync_progress()
        title = f"{progress.frames} frames: {evaluation.metrics.label()}"
        picture = self.checkpoints.picture(LATEST)
        with self.times("checkpoints"):
            latest = self.checkpoints.save(self.checkpoint, LATEST, progress.frames)
        with self.times("figures"):
            self.task.evaluation_figure(evaluation, picture, q_network, title)
        if is_best:
            self.checkpoints.keep_as(latest, BEST)
            shutil.copyfile(picture, self.checkpoints.picture(BEST))
        return evaluation, wall_time_s

    def _evaluation(self, final: bool, checkpoint_due: bool) -> dict[str, float]:
        """Evaluate between batches (its scalars), or fork :meth:`_evaluate` (and the
        checkpoint due now) and take its scalars in ``eval.overlap_frames`` later (the
        loop has taken in the evaluation out before, if any)."""
        if self.overlap is None or final:
            self._evaluate()
            return eval_metrics(self.last_eval, self.history)

        def in_the_child() -> tuple[Evaluation, float]:
            done = self._evaluate()
            if checkpoint_due:  # as after this frame's log line, between batches
                progress = self.progress
                progress.last_logged_frames = max(progress.last_logged_frames, progress.frames)
                self.save_step_checkpoint()
            return done

        progress = self.progress
        self.pending = ForkedEvaluation(
            in_the_child, progress.frames, progress.episodes, progress.frames + self.overlap
        )
        return {}

    def _succeeded(self) -> bool:
        """Whether the run stops here: ``train.stop_when`` and a successful last evaluation."""
        stop_on_success = self.cfg.train.stop_when.name != "never"
        return stop_on_success and self.last_eval is not None and self.last_eval.success

    def _count(
        self, evaluation: Evaluation, wall_time_s: float, frames: int, episodes: int
    ) -> bool:
        """The evaluation in the progress and the history; ``True`` if the best so far."""
        self.progress.count_evaluation(
            evaluation.success, wall_time_s, self.task.num_envs, frames, episodes
        )
        self.last_eval = evaluation
        return self.history.add(evaluation)

    def _take_in_pending(self) -> None:
        """Wait for the forked evaluation, count it, log the lines held since it began."""
        pending, self.pending = self.pending, None
        if pending is None:
            return
        with self.times("evaluation_wait"):
            evaluation, wall_time_s = pending.result()
        self._count(evaluation, wall_time_s, pending.frames, pending.episodes)
        held, self._held_logs = self._held_logs, []
        frames, metrics = held[0]  # the line of the evaluation's frame, its scalars first
        held[0] = (frames, {**eval_metrics(evaluation, self.history), **metrics})
        for frames, metrics in held:
            self._write_log(frames, metrics)

    def _evaluate_held_out(self) -> dict[str, dict[str, Any]]:
        """The final policy on each goal held out of training (``goal.held_out``), and
        their picture together (``figures/held_out.png``)."""
        q_network = self.agent.q_network
        evaluations = {}
        for name, evaluator in self.task.held_out_evaluators().items():
            try:
                evaluations[name] = evaluator(q_network, q_value_net(q_network))
            finally:
                evaluator.close()
        self._draw(self.figures.held_out(evaluations))
        return {name: evaluation.as_dict() for name, evaluation in evaluations.items()}
