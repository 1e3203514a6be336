"""Work-arounds for costs of the pinned libraries on the training hot path and at start-up.

Applied by the entry points that train or time training (``train_cli``,
``bench``) and by the wandb logger's builder, never on ``import circle_agent``.
"""

from __future__ import annotations

import contextlib
import sys
from collections.abc import Iterator


@contextlib.contextmanager
def pandas_probe_skipped() -> Iterator[bool]:
    """Mark pandas as not importable for the block; yields whether it did.

    tensordict 0.14.3's ``TensorDict.from_any``, which ``TensorDictModule``
    runs on every output tensor of every call, asks
    ``importlib.util.find_spec("pandas")`` each time. Unless pandas has been
    imported, that is a fresh search of ``sys.path`` per call, a sizeable
    share of a DQN loss forward and of a policy step (BENCHMARKS.md). A
    ``None`` entry in ``sys.modules`` is Python's own marker for "cannot be
    imported": ``find_spec`` then answers at once.

    The marker is set only around training (the train CLI's job, the bench's
    main), which never imports pandas, whether it is installed or not (rliable
    installs it), and it is taken away afterwards: a later ``import pandas``
    in the same process (a report, a test) works as it would without it.
    Collector workers started with ``fork`` inherit it; workers started with
    ``spawn`` do not, and pay the search. Where pandas is already imported
    nothing changes.
    """
    with _unimportable("pandas") as marked:
        yield marked


@contextlib.contextmanager
def ray_left_out(leave_out: bool) -> Iterator[bool]:
    """With ``leave_out``, mark Ray as not importable for the block; yields whether it did.

    torchrl 0.14.1's ``torchrl.data`` imports ``ray`` wherever it is installed (its Ray
    replay buffer's module), which this project's dependencies always install: start-up
    time, and memory of the trainer that each forked evaluation inherits (BENCHMARKS.md,
    issue 37). The train CLI imports the training loop, and with it torchrl, and runs it
    inside this block for a single run whose collector is not ``collector=ray``. torchrl's
    modules imported meanwhile take Ray as missing for the rest of the process, so the
    block is never used where a later job of the process could want Ray (a multirun's
    jobs). The marker is taken away afterwards; where Ray is imported already nothing
    changes.
    """
    if not leave_out:
        yield False
        return
    with _unimportable("ray") as marked:
        yield marked


@contextlib.contextmanager
def _unimportable(module: str) -> Iterator[bool]:
    """``module`` marked as not importable for the block (a ``None`` entry in
    ``sys.modules``, Python's own marker), unless it is imported already; yields whether
    it was marked, and takes the marker away afterwards."""
    if module in sys.modules:
        yield False
        return
    sys.modules[module] = None
    try:
        yield True
    finally:
        if sys.modules.get(module, 0) is None:
            del sys.modules[module]


def wandb_launch_inputs_read_only_when_staged() -> None:
    """``wandb.init`` applies W&B Launch's staged job inputs only where some were staged.

    wandb 0.2x's ``Run`` imports ``wandb.sdk.launch.inputs.internal`` at every init to
    apply the job inputs staged in that module's singleton, and the import pulls in
    wandb's public API clients: about 1 s of a run's start-up here (``python -X
    importtime``). Inputs are staged only through that module, so where it has not been
    imported there is nothing to apply, and the import is skipped; where it has, wandb
    applies them as it would. Does nothing if wandb's method is gone or already wrapped.
    """
    from wandb.sdk import wandb_run

    apply = getattr(wandb_run.Run, "_detect_and_apply_job_inputs", None)
    if apply is None or getattr(apply, "only_when_staged", False):
        return

    def apply_when_staged(run: wandb_run.Run) -> None:
        if "wandb.sdk.launch.inputs.internal" in sys.modules:
            apply(run)

    apply_when_staged.only_when_staged = True  # type: ignore[attr-defined]
    wandb_run.Run._detect_and_apply_job_inputs = apply_when_staged
