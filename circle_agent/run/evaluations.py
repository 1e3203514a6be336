"""A training run's greedy evaluations, as a hook of its loop.

Every ``eval.interval`` frames, and at the budget's end, :class:`Evaluations` rolls out
the greedy policy (``task.make_evaluator()``), counts it in the run's progress and
history, and saves ``latest.pt`` (and ``best.pt``) with the picture of the rollout. By
default the rollout runs in a forked copy of the run while training goes on
(``eval.overlap_frames``, ``run/forked_evaluation.py``): the log lines made meanwhile
are held by the scalar log and written, the evaluation's scalars first, when the result
is taken in. At the end, the final policy drives each goal held out of training
(``goal.held_out``).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from circle_agent.dqn.network import q_value_net
from circle_agent.run.forked_evaluation import ForkedEvaluation
from circle_agent.run.hooks import Hook
from circle_agent.run.progress import eval_metrics, next_multiple

if TYPE_CHECKING:
    from circle_agent.reporting.run_figures import RunFigures
    from circle_agent.run.checkpoint import CheckpointHook
    from circle_agent.run.loggers import RunLog
    from circle_agent.run.progress import RunState
    from circle_agent.tasks.base import Task
    from circle_agent.tasks.evaluation import Evaluation


class Evaluations(Hook):
    """The run's evaluations: between batches (``overlap`` ``None``) or forked, each taken
    in ``overlap`` frames later or at the next evaluation point, whichever comes first."""

    def __init__(
        self,
        task: Task,
        q_network: Any,
        interval: int,
        overlap: int | None,
        state: RunState,
        checkpoints: CheckpointHook,
        log: RunLog,
        figures: RunFigures,
        stop_on_success: bool = False,
    ) -> None:
        self.task, self.q_network = task, q_network
        self.interval, self.overlap = interval, overlap
        self.state, self.checkpoints, self.log = state, checkpoints, log
        self.figures, self.stop_on_success = figures, stop_on_success
        self.evaluator = task.make_evaluator()
        self.next = next_multiple(state.progress.frames, interval)
        self.pending: ForkedEvaluation | None = None
        """The forked evaluation whose result is out."""
        self.writing: ForkedEvaluation | None = None
        """The forked evaluation taken in whose child is still writing its files."""
        self.child_peak_mb: float | None = None
        """The largest peak resident memory of a forked evaluation's process, in MB."""
        if overlap is not None:
            # Each forked child draws its picture with matplotlib: imported here, once,
            # every child inherits it instead of importing it again.
            import circle_agent.common.plots  # noqa: F401

    def after_batch(self, state: RunState) -> None:
        frames = state.progress.frames
        due = frames >= self.next or state.final
        if self.pending is not None and frames >= self.pending.due:
            self.take_in(files=False)
        if due or self.checkpoints.due(state):  # files written at this batch, after its own
            self.take_in()
        # A success just taken in ends the run at this batch (train.stop_when): no new one.
        if not due or (self.stop_on_success and state.succeeded):
            return
        self.next = next_multiple(frames, self.interval)
        if self.overlap is None or state.final:
            evaluation, _, is_best = self.evaluate()
            self.save(evaluation, is_best)
            self.log.evaluated(eval_metrics(state.last_eval, state.history))
        else:
            self._fork(state)
            self.log.evaluated({})
            self.log.hold()

    def evaluate(self) -> tuple[Evaluation, float, bool]:
        """A greedy rollout, counted; the evaluation, the run's wall clock when it ended
        and whether it is the best so far."""
        state, q_network = self.state, self.q_network
        with state.times("evaluation_rollouts"):
            evaluation = self.evaluator(q_network, q_value_net(q_network))
        wall_time_s = state.elapsed_s()
        progress = state.progress
        is_best = state.count(evaluation, wall_time_s, progress.frames, progress.episodes)
        return evaluation, wall_time_s, is_best

    def save(self, evaluation: Evaluation, is_best: bool) -> None:
        """``latest.pt`` with the picture of ``evaluation``, both also as ``best.pt``'s."""
        q_network, frames = self.q_network, self.state.progress.frames
        title = f"{frames} frames: {evaluation.metrics.label()}"

        def draw(picture):
            self.task.evaluation_figure(evaluation, picture, q_network, title)

        self.checkpoints.save_evaluated(self.state, is_best, draw)

    def _fork(self, state: RunState) -> None:
        """:meth:`evaluate` in a forked child, which sends the evaluation back and then
        writes its files and the step checkpoint due at this frame (as it would be,
        after this frame's log line, between batches)."""
        with_checkpoint = self.checkpoints.claim(state)
        progress = state.progress

        def then(done: tuple[Evaluation, float, bool]) -> None:
            evaluation, _, is_best = done
            self.save(evaluation, is_best)
            if with_checkpoint:
                progress.last_logged_frames = max(progress.last_logged_frames, progress.frames)
                self.checkpoints.save_step(self.state)

        self.pending = ForkedEvaluation(
            self.evaluate, progress.frames, progress.episodes, progress.frames + self.overlap,
            then,
        )

    def take_in(self, files: bool = True) -> None:
        """Wait for the forked evaluation's result, if one is out, count it, and let the
        scalar log write the lines it held since; with ``files``, also wait until the
        child has written its checkpoints and picture (before the run writes its own)."""
        pending, self.pending = self.pending, None
        state = self.state
        if pending is not None:
            with state.times("evaluation_wait"):
                evaluation, wall_time_s, _ = pending.result()
            state.count(evaluation, wall_time_s, pending.frames, pending.episodes)
            self.log.release(eval_metrics(evaluation, state.history))
            self.writing = pending
        if files and self.writing is not None:
            writing, self.writing = self.writing, None
            with state.times("evaluation_wait"):
                writing.finish()
            self.child_peak_mb = max(self.child_peak_mb or 0.0, writing.peak_rss_mb)

    def at_end(self, state: RunState) -> None:
        """The final policy on each goal held out of training, and their picture together
        (``figures/held_out.png``)."""
        q_network = self.q_network
        evaluations = {}
        for name, evaluator in self.task.held_out_evaluators().items():
            try:
                evaluations[name] = evaluator(q_network, q_value_net(q_network))
            finally:
                evaluator.close()
        self.log.images(self.figures.held_out(evaluations))
        state.held_out = {name: evaluation.as_dict() for name, evaluation in evaluations.items()}

    def close(self) -> None:
        for child in (self.pending, self.writing):
            if child is not None:  # the run is failing: let the child finish
                child.wait()
        self.evaluator.close()
