"""The replay buffers' storage: torchrl's ``LazyTensorStorage``, whose sampled rows are
gathered with ``index_select``.

``LazyTensorStorage.get`` indexes each stored tensor with the sampled indices
(``tensor[index]``, aten's advanced indexing). For a one-dimensional index along the
first dimension that is the same gather as ``tensor.index_select(0, index)``, which aten
runs with a kernel of its own: 3.5x faster for the ``[100000, 4]`` observations and the
one-dimensional actions of the default buffer (BENCHMARKS.md). torchrl has no such
option, so :class:`GatheringStorage` takes that one case and leaves every other index
(slices, integers, lists, a storage that is not a tensordict) to torchrl.
"""

from __future__ import annotations

from typing import Any

import torch
from tensordict import is_tensor_collection
from torchrl.data import LazyTensorStorage


class GatheringStorage(LazyTensorStorage):
    """``LazyTensorStorage`` that answers a one-dimensional integer tensor of indices
    with ``index_select`` on each stored tensor: the same rows, in the same
    tensordict layout, as torchrl's ``storage[index]``."""

    def get(self, index: Any) -> Any:
        if not (
            isinstance(index, torch.Tensor)
            and index.ndim == 1
            and index.dtype in (torch.int64, torch.int32)
            and self.initialized
            and is_tensor_collection(self._storage)
        ):
            return super().get(index)
        stored = self._storage if self._is_full else self._storage[: self._len_along_dim0]
        return stored.apply(lambda tensor: tensor.index_select(0, index), batch_size=[len(index)])
