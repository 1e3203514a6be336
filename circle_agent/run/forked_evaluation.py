"""Greedy evaluations that run in a forked copy of the training process.

An evaluation (a 2,000-step greedy rollout, its checkpoints and its picture) took
about a fifth of a run's wall clock in the training process, while the second core
mostly waited for the collector's next batch. With ``eval.overlap_frames=N`` (2,560 by
default) the trainer forks at the evaluation point. The child is the run frozen at that
frame and does what the trainer would have done there: the rollout, the evaluation's
count in the history, ``latest.pt``, ``best.pt``, the picture and a periodic checkpoint
due at that frame. It sends the evaluation back as soon as the rollout is counted, then
writes those files and exits. Training goes on in the parent, which takes the result in
at its first batch ``N`` frames later (waiting for it if the child is not done) and logs
it at the frame it was made at; it waits for the child's files only where it writes
files itself (a periodic checkpoint, the next evaluation, the run's end). So a run
writes the numbers and checkpoints of evaluations between batches, and a run that stops at its
first success (``train.stop_when``) stops ``N`` frames after it, or at the next
evaluation point if that comes sooner. (A run killed with SIGKILL while a result is out
loses the log lines held for it; a resume goes on from the checkpoints, which the child
wrote.) torchrl's trainers evaluate between batches in the training process, as
``eval.overlap_frames=null`` does.

Where ``os.fork`` is missing, or with ``collector=ray`` (Ray's client does not survive a
fork), evaluations stay in the training process.
"""

from __future__ import annotations

import logging
import os
import pickle
import signal
import sys
import traceback
import warnings
from collections.abc import Callable
from typing import Any, BinaryIO

from omegaconf import DictConfig

from circle_agent.run.memory import ru_maxrss_mb


def overlap_frames(cfg: DictConfig) -> int | None:
    """Frames of training beside each evaluation (``eval.overlap_frames``), or ``None``
    where evaluations run between batches (the setting, no ``fork``, or Ray)."""
    frames = cfg.eval.overlap_frames
    if frames is None or not hasattr(os, "fork") or cfg.collector.kind == "ray":
        return None
    return int(frames)


class ForkedEvaluation:
    """``evaluate()`` run in a forked child, then ``then(value)`` there on its return value.

    :meth:`result` waits for the return value, which the child sends as soon as
    ``evaluate`` returns; :meth:`finish` waits for ``then`` (the evaluation's files) and
    the child's exit. ``frames`` and ``episodes`` are the run's counters at the fork,
    ``due`` the frames at which the trainer takes the result in. An exception in the
    child is raised again by :meth:`result` (in ``evaluate``) or :meth:`finish` (in
    ``then``), as a ``RuntimeError`` naming it if it does not pickle.
    """

    def __init__(
        self,
        evaluate: Callable[[], Any],
        frames: int,
        episodes: int,
        due: int,
        then: Callable[[Any], None] | None = None,
    ) -> None:
        self.frames, self.episodes, self.due = frames, episodes, due
        read, write = os.pipe()
        with warnings.catch_warnings():
            # Python 3.12+ warns of forking a process with threads (the logger's, the
            # collector's); the child touches none of what they hold (_leave_the_parents_io).
            warnings.simplefilter("ignore", DeprecationWarning)
            pid = os.fork()
        if pid == 0:  # the child: the run as it is at ``frames``
            os.close(read)
            _run_child(evaluate, then or (lambda value: None), write)
        os.close(write)
        self._pid, self._pipe = pid, os.fdopen(read, "rb")
        self._result_read = self._exited = False
        self.peak_rss_mb: float | None = None
        """The child's peak resident memory in MB (the kernel's), once it is reaped."""

    def _message(self, what: str) -> Any:
        """The child's next message, ``(failed, value)``; its failure raised."""
        try:
            failed, value = pickle.load(self._pipe)
        except EOFError:
            status = self._reap()
            raise RuntimeError(
                f"the evaluation at {self.frames} frames (process {self._pid}) ended "
                f"without {what} (wait status {status})"
            ) from None
        if failed:
            self._reap()
            raise value
        return value

    def _reap(self) -> int:
        self._exited = True
        self._pipe.close()
        _, status, usage = os.wait4(self._pid, 0)
        self.peak_rss_mb = ru_maxrss_mb(usage)  # a forked child's own: it did not exec
        return status

    def result(self) -> Any:
        """The return value of ``evaluate``, once the child has sent it."""
        if self._result_read:
            raise RuntimeError("the result of this evaluation was taken already")
        self._result_read = True
        return self._message("a result")

    def finish(self) -> None:
        """Wait until the child has done ``then`` and exited (after :meth:`result`)."""
        if not self._exited:
            self._message("writing its files")
            self._reap()

    def wait(self) -> None:
        """Let the child finish its files and reap it, what it sends read to its exit and
        dropped (the run is failing): a child left on a full pipe would die unwritten."""
        if not self._exited:
            self._pipe.read()
            self._reap()


def _run_child(evaluate: Callable[[], Any], then: Callable[[Any], None], write: int) -> None:
    """Evaluate and send ``(failed, value)`` down the pipe, then do ``then(value)`` and
    send ``(failed, None)``; exit without the parent's exit handlers (its logger, its
    collector, buffered output belong to the parent)."""
    failed = True
    try:
        with os.fdopen(write, "wb") as pipe:
            _leave_the_parents_io()
            # A Ctrl-C reaches the whole process group: the parent stops after its
            # batch and waits for this evaluation, which finishes its files first.
            signal.signal(signal.SIGINT, signal.SIG_IGN)
            signal.signal(signal.SIGTERM, signal.SIG_IGN)
            failed, value = _send(pipe, evaluate)
            if not failed:
                failed, _ = _send(pipe, lambda: then(value))
    finally:
        os._exit(1 if failed else 0)


def _send(pipe: BinaryIO, step: Callable[[], Any]) -> tuple[bool, Any]:
    """Run ``step`` and send ``(False, its value)`` down ``pipe``, or ``(True, its
    exception)``; returns what it sent."""
    try:
        payload: tuple[bool, Any] = (False, step())
    except BaseException as error:
        error.add_note(f"in the forked evaluation:\n{traceback.format_exc()}")
        payload = (True, error)
    try:
        data = pickle.dumps(payload)
    except Exception:
        payload = (True, RuntimeError(f"the evaluation failed: {payload[1]!r}"))
        data = pickle.dumps(payload)
    pipe.write(data)
    pipe.flush()
    return payload


def _leave_the_parents_io() -> None:
    """Keep the child off what the parent's threads own: its console (which the wandb
    logger captures), its log handlers, and wandb's telemetry on first imports (a
    module imported first here would report to the parent's wandb run, which raises
    ``ForkedError`` in a forked process)."""
    sys.stdout = sys.stderr = open(os.devnull, "w")  # noqa: SIM115 - until os._exit
    logging.disable(logging.CRITICAL)
    if "wandb" in sys.modules:
        from wandb.sdk.lib import import_hooks

        import_hooks.unregister_all_post_import_hooks()
