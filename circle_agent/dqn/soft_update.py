"""torchrl's ``SoftUpdate`` with one fused in-place ``lerp`` per update (``loss.fast=true``)."""

from __future__ import annotations

import torch
from tensordict import TensorDictBase
from torchrl.objectives.utils import SoftUpdate


class ForeachSoftUpdate(SoftUpdate):
    """``SoftUpdate`` (``target <- (1 - tau) target + tau online``) in one ``_foreach_lerp_``.

    torchrl's ``SoftUpdate.step`` lerps TensorDicts through their ``.data``
    views, which builds new TensorDicts on every call, several times the cost
    of one ``torch._foreach_lerp_`` over the same tensors (BENCHMARKS.md).
    Same arithmetic (``tests/dqn/test_loss.py``
    compares both over several updates). Only the per-tensor step is
    replaced: ``SoftUpdate.step`` (its checks included), initialisation,
    state dict and the loss's parameters are torchrl's.
    """

    def __init__(self, loss_module, **kwargs):
        super().__init__(loss_module, **kwargs)
        for key, source in self._sources.items():
            target = self._targets.get(f"target_{key}")
            if list(source.keys(True, True)) != list(target.keys(True, True)):
                raise ValueError(f"target_{key} does not mirror {key}")

    def _step(self, p_source: TensorDictBase, p_target: TensorDictBase) -> None:
        with torch.no_grad():
            torch._foreach_lerp_(
                list(p_target.values(True, True)), list(p_source.values(True, True)), 1 - self.eps
            )
