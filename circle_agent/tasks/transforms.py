"""TorchRL transforms every task's env ends with: episode bookkeeping.

:func:`finish_env` appends, in this order, ``StepCounter(max_steps)``
(truncation, ``step_count``), ``RewardSum`` (``episode_reward``),
``InitTracker`` (``is_init``) and :class:`EpisodeCounter` (``episode``), and
seeds the env before anyone's first reset (a collector resets at
construction).
"""

from __future__ import annotations

import torch
from tensordict import TensorDictBase
from torchrl.data import Composite, Unbounded
from torchrl.envs import InitTracker, RewardSum, StepCounter, Transform, TransformedEnv

EPISODE_KEY = "episode"


class EpisodeCounter(Transform):
    """``episode``: each environment's own episode index (0, 1, 2, ...).

    torchrl's ``TrajCounter`` numbers trajectories across all environments;
    per-episode schedules (the report's epsilon per episode) need each
    environment's own count, so with N robots every robot's k-th episode
    gets index k. Counts live here, in the env, not in a global counter.
    """

    def __init__(self) -> None:
        super().__init__(in_keys=[], out_keys=[EPISODE_KEY])
        self._count: torch.Tensor | None = None

    def _reset(self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase):
        shape = tensordict_reset.batch_size
        if self._count is None or self._count.shape != shape:
            self._count = torch.full(shape, -1, dtype=torch.int64)
        mask = None if tensordict is None else tensordict.get("_reset", None)
        reset = torch.ones(shape, dtype=torch.bool) if mask is None else mask.reshape(shape)
        self._count = torch.where(reset, self._count + 1, self._count)
        tensordict_reset.set(EPISODE_KEY, self._count.unsqueeze(-1).clone())
        return tensordict_reset

    def _step(self, tensordict: TensorDictBase, next_tensordict: TensorDictBase):
        next_tensordict.set(EPISODE_KEY, tensordict.get(EPISODE_KEY).clone())
        return next_tensordict

    def transform_observation_spec(self, observation_spec: Composite) -> Composite:
        observation_spec[EPISODE_KEY] = Unbounded(
            (*observation_spec.shape, 1), dtype=torch.int64, device=observation_spec.device
        )
        return observation_spec


def finish_env(env: TransformedEnv, max_steps: int, seed: int | None) -> TransformedEnv:
    """``env`` with the episode transforms appended, seeded with ``seed`` (if given)."""
    env.append_transform(StepCounter(max_steps))
    env.append_transform(RewardSum())
    env.append_transform(InitTracker())
    env.append_transform(EpisodeCounter())
    if seed is not None:
        env.set_seed(seed)
    return env
