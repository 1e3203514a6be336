"""The TurtleBot's discrete actions: the omega grid and the transform onto it.

:class:`DiscreteOmegaAction` is written here because torchrl 0.14.1's
``ActionDiscretizer`` places bins at interval medians (e.g. +-0.952 for 21
bins on [-1, 1], not the grid -1, -0.9, ..., 1) and produces a
``MultiCategorical`` spec that ``QValueActor`` rejects. This transform exposes
a ``Categorical(n)`` action and maps index ``i`` to exactly
``linspace(low, high, n)[i]``.
"""

from __future__ import annotations

import torch
from torchrl.data import Categorical, Composite
from torchrl.envs import Transform


def omega_grid(low: float, high: float, n: int) -> torch.Tensor:
    """``n`` evenly spaced values from ``low`` to ``high`` (float64).

    Computed as ``(low (n-1-i) + high i) / (n-1)``: for the default grid the
    numerator is an integer, so every value is the correctly rounded decimal
    (index 11 of 21 on [-1, 1] is exactly ``0.1``; ``linspace`` gives
    0.10000000000000009).
    """
    index = torch.arange(n, dtype=torch.float64)
    return (low * (n - 1 - index) + high * index) / (n - 1)


class DiscreteOmegaAction(Transform):
    """Maps a ``Categorical(n)`` action index to the omega grid ``linspace(low, high, n)``.

    The outer (policy-side) ``action`` is a long index of shape ``batch``; the
    base environment receives the float omega of shape ``batch + (1,)``.
    """

    def __init__(self, low: float, high: float, n: int, action_key: str = "action"):
        super().__init__(in_keys_inv=[action_key], out_keys_inv=[action_key])
        self.register_buffer("grid", omega_grid(low, high, n))

    @property
    def n(self) -> int:
        return self.grid.numel()

    def _inv_apply_transform(self, action: torch.Tensor) -> torch.Tensor:
        return self.grid[action.long()].unsqueeze(-1)

    def transform_input_spec(self, input_spec: Composite) -> Composite:
        input_spec = input_spec.clone()
        key = ("full_action_spec", self.in_keys_inv[0])
        base_spec = input_spec[key]
        self.grid = self.grid.to(base_spec.dtype)
        input_spec[key] = Categorical(
            self.n, shape=base_spec.shape[:-1], device=base_spec.device, dtype=torch.int64
        )
        return input_spec

    def __repr__(self) -> str:
        low, high = self.grid[0].item(), self.grid[-1].item()
        return f"{type(self).__name__}(low={low}, high={high}, n={self.n})"
