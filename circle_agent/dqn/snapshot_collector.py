"""The ``collector=async`` collector: torchrl's ``MultiAsyncCollector`` on a weight snapshot."""

from __future__ import annotations

import copy

import torch
from tensordict import TensorDict
from tensordict.nn import TensorDictModuleBase
from torchrl.collectors import MultiAsyncCollector


class SnapshotAsyncCollector(MultiAsyncCollector):
    """``MultiAsyncCollector`` whose worker acts with a snapshot of the learner's weights.

    torchrl moves the policy it is given into shared memory and its worker
    reads those weights while it collects: handed the learner's own policy,
    the worker would see each Adam step the moment it lands, part-way through
    a batch, and a run would depend on the timing of the two processes. This
    collector hands torchrl a copy of the policy and writes the learner's
    weights (epsilon included) into it only in ``update_policy_weights_()``,
    which torchrl's iterator calls between two batches, while the worker
    waits (``update_at_each_batch``): every batch is collected with one set
    of weights, and the same seed gives the same run.

    Where the snapshot's tensors are in shared memory (a CPU policy), the worker
    reads the snapshot itself, so that write is the whole update. torchrl's
    weight-sync scheme would copy the same values into the same memory again and
    then wait for the worker's acknowledgement: 1.8 ms per batch on the trainer's
    path (BENCHMARKS.md), which this collector leaves out. Elsewhere torchrl's
    update runs as well. :meth:`shutdown` stops the schemes while the interpreter
    still runs: a scheme that never sent stops its worker through a queue whose
    feeder thread it starts then, which cannot start during the interpreter's exit.
    """

    def __init__(self, create_env_fn: list, policy: TensorDictModuleBase, **kwargs) -> None:
        self._learner_weights = TensorDict.from_module(policy)
        snapshot = copy.deepcopy(policy)
        self._snapshot_weights = TensorDict.from_module(snapshot)
        super().__init__(create_env_fn, policy=snapshot, update_at_each_batch=True, **kwargs)
        self._worker_reads_snapshot = all(
            tensor.is_shared() and tensor.device.type == "cpu"
            for tensor in self._snapshot_weights.values(True, True)
        )
        """Whether the worker's policy reads the snapshot's own (shared) memory."""

    def update_policy_weights_(self, *args, **kwargs) -> None:
        if not args and not kwargs:
            with torch.no_grad():
                self._snapshot_weights.update_(self._learner_weights)
            if getattr(self, "_worker_reads_snapshot", False):
                return
        super().update_policy_weights_(*args, **kwargs)

    def shutdown(self, *args, **kwargs) -> None:
        try:
            super().shutdown(*args, **kwargs)
        finally:
            for scheme in (getattr(self, "_weight_sync_schemes", None) or {}).values():
                scheme.shutdown()
