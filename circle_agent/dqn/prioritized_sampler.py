"""The sampler of ``replay_buffer=prioritized`` (``dqn/replay_buffer.py`` builds it)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import torch
from torchrl.data.replay_buffers.samplers import Sampler
from torchrl.data.replay_buffers.storages import Storage


class ProportionalPrioritizedSampler(Sampler):
    """Proportional prioritized replay (Schaul et al. 2016) in plain torch.

    Sample ``i`` is drawn with probability ``p_i / sum p``, ``p_i = (priority_i +
    eps) ** alpha``; new samples get the largest priority seen so far. Each
    batch carries ``priority_weight = (N P(i)) ** -beta``, normalised by the
    largest weight in the buffer, which ``DQNLoss`` applies to the loss.

    Written here because torchrl's ``PrioritizedSampler`` keeps its sum tree
    in torchrl's C++ extension, and the torchrl 0.14.1 wheel cannot load that
    extension beside torch 2.13 (undefined symbol): it raises
    "SumSegmentTreeFp32 is not available". This sampler keeps priorities in a
    tensor and draws with ``torch.multinomial``: O(N) per batch, fast enough at the
    default 100k transitions (BENCHMARKS.md).
    """

    def __init__(self, max_capacity: int, alpha: float, beta: float, eps: float = 1e-8):
        self.alpha, self.beta, self.eps = float(alpha), float(beta), float(eps)
        self._priorities = torch.zeros(max_capacity, dtype=torch.float64)
        self._max_priority = 1.0

    def extend(self, index: torch.Tensor) -> None:
        self._priorities[torch.as_tensor(index, dtype=torch.long)] = self._max_priority

    def add(self, index: int) -> None:
        self.extend(torch.as_tensor([index]))

    def sample(self, storage: Storage, batch_size: int) -> tuple[torch.Tensor, dict]:
        count = len(storage)
        if count == 0:
            raise RuntimeError("Cannot sample from an empty storage.")
        priorities = self._priorities[:count]
        probabilities = priorities / priorities.sum()
        index = torch.multinomial(probabilities, batch_size, replacement=True, generator=self._rng)
        # Importance weights, normalised by the largest one (the rarest sample).
        smallest = probabilities[probabilities > 0].min()
        weight = (probabilities[index] / smallest) ** -self.beta
        return index, {"priority_weight": weight.to(torch.float32)}

    def update_priority(
        self,
        index: torch.Tensor,
        priority: torch.Tensor,
        *,
        storage: Storage | None = None,
    ) -> None:
        index = torch.as_tensor(index, dtype=torch.long).reshape(-1)
        priority = torch.as_tensor(priority, dtype=torch.float64).detach().reshape(-1)
        value = (priority + self.eps) ** self.alpha
        self._priorities[index] = value
        self._max_priority = max(self._max_priority, float(value.max()))

    def state_dict(self) -> dict[str, Any]:
        return {"priorities": self._priorities.clone(), "max_priority": self._max_priority}

    def load_state_dict(self, state_dict: dict[str, Any]) -> None:
        self._priorities.copy_(state_dict["priorities"])
        self._max_priority = float(state_dict["max_priority"])

    def _empty(self) -> None:
        self._priorities.zero_()
        self._max_priority = 1.0

    def dumps(self, path: str | Path) -> None:
        path = Path(path)
        path.mkdir(parents=True, exist_ok=True)
        torch.save(self.state_dict(), path / "sampler.pt")

    def loads(self, path: str | Path) -> None:
        self.load_state_dict(torch.load(Path(path) / "sampler.pt", weights_only=True))

    def __repr__(self) -> str:
        return f"{type(self).__name__}(alpha={self.alpha}, beta={self.beta})"
