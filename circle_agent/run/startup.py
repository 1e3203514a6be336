"""Python's cyclic garbage collector through a training command's start-up.

Importing torch, tensordict (with ``torch._dynamo`` and SymPy), torchrl, dm_control and
Hydra makes about half a million objects, nearly all of which live as long as the
process. CPython's collector walks every one of them at each full collection, and the
imports set off several (BENCHMARKS.md has the count and the seconds).

``python -m circle_agent.train`` calls :func:`collection_paused` before its first import.
The trainer calls :func:`collection_resumed` once its task, learner and checkpoints are
built and before its collector forks a worker: one collection, then what survives goes
into the permanent generation (``gc.freeze``) and collection runs again. Later
collections skip those objects, and the processes forked from the trainer (the
collector's worker, the forked evaluations) do not write to the pages that hold them
when they collect, as the ``gc`` module's documentation advises for a process that
forks. A multirun resumes collection as it starts (``CollectionResumedForSweeps`` in
``run/sweeps.py``), so that its parent, which may only wait for a launcher's workers, and
its jobs run as usual.
"""

from __future__ import annotations

import gc

_paused = False


def collection_paused() -> None:
    """Stop automatic collection until :func:`collection_resumed` (if it runs)."""
    global _paused
    if gc.isenabled():
        gc.disable()
        _paused = True


def collection_resumed() -> None:
    """Collect, freeze what survives and collect automatically again, where
    :func:`collection_paused` stopped it; otherwise nothing."""
    global _paused
    if _paused:
        _paused = False
        gc.collect()
        gc.freeze()
        gc.enable()

