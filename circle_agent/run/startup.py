"""Python's cyclic garbage collector through a training command's start-up.

Importing torch, tensordict (with ``torch._dynamo`` and SymPy), torchrl, dm_control and
Hydra makes about 700,000 objects, nearly all of which live as long as the process.
CPython's collector walks every tracked object of a generation at each of its
collections, and the imports set off several full ones (BENCHMARKS.md has the counts
and the seconds).

``python -m circle_agent.train`` calls :func:`collection_paused` before its first import and
:func:`kept_unscanned` after the program's own imports (torch, tensordict, Hydra): what
they made goes into the permanent generation (``gc.freeze``) without a collection. Those
imports leave little garbage (about one object in 35 unreachable, some 2 MB of the
trainer's and its worker's peak memory together), which stays.
The trainer calls :func:`collection_resumed` once its task, learner and checkpoints are
built and before its collector forks a worker: it collects what was made since (the
config Hydra composed, of which most is garbage, and the trainer's own imports), freezes
what survives and lets collection run again.

Each collection walks only the objects made since the last freeze. Later collections
skip the frozen ones, and the processes forked from the trainer (the collector's worker,
the forked evaluations) do not write to the pages that hold them when they collect, as
the ``gc`` module's documentation advises for a process that forks. A multirun resumes
collection as it starts (``CollectionResumedForSweeps`` in ``run/sweeps.py``), so that
its parent, which may only wait for a launcher's workers, and its jobs run as usual.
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


def kept_unscanned() -> None:
    """Freeze every object made so far, without a collection, while collection is paused
    (:func:`collection_paused`); otherwise nothing."""
    if _paused:
        gc.freeze()


def collection_resumed() -> None:
    """Collect, freeze what survives and collect automatically again, where
    :func:`collection_paused` stopped it; otherwise nothing."""
    global _paused
    if _paused:
        _paused = False
        gc.collect()
        gc.freeze()
        gc.enable()
