"""TorchRL transforms that adapt the dm_control task to DQN.

Only what torchrl 0.14.1 lacks is written here:

* :class:`DiscreteOmegaAction` -- torchrl's ``ActionDiscretizer`` places bins
  at interval medians (e.g. +-0.952 for 21 bins on [-1, 1], not the grid
  -1, -0.9, ..., 1) and produces a ``MultiCategorical`` spec that
  ``QValueActor`` rejects. This transform exposes a ``Categorical(n)`` action
  and maps index ``i`` to exactly ``linspace(low, high, n)[i]``.
* :class:`CircleRewardTransform` -- replaces the reward with a
  :class:`~circle_agent.rewards.CircleReward` evaluated on the next float32
  position and velocity. The single-robot env needs it: dm_control's float64
  reward, cast to float32, can differ in the last bit from the float32
  reward that ``MultiRobotEnv`` computes, and one robot must learn from the
  same numbers in both.

The policy observation is built from torchrl's ``ObservationNorm`` and
``CatTensors`` (see :func:`policy_observation`).
"""

from __future__ import annotations

import torch
from tensordict import TensorDictBase
from torchrl.data import Categorical, Composite, Unbounded
from torchrl.envs import CatTensors, Compose, ObservationNorm, Transform

from circle_agent.rewards import CircleReward

POLICY_OBSERVATION_KEY = "observation"
EPISODE_KEY = "episode"
OBSERVATION_KEYS = {"xy": ("position",), "xy_heading": ("position", "heading")}
"""The task observations that make up each ``env.obs`` choice, in order."""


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


class CircleRewardTransform(Transform):
    """Sets ``reward`` to ``reward_fn(next position, next velocity)`` on every step."""

    def __init__(self, reward_fn: CircleReward):
        super().__init__(in_keys=["position", "velocity"], out_keys=["reward"])
        self.reward_fn = reward_fn
        self._dtype = torch.get_default_dtype()

    def transform_reward_spec(self, reward_spec: Composite) -> Composite:
        # Read the reward dtype once, here, rather than from the parent's
        # specs on every step.
        self._dtype = reward_spec[self.out_keys[0]].dtype
        return reward_spec

    def _step(self, tensordict: TensorDictBase, next_tensordict: TensorDictBase) -> TensorDictBase:
        position, velocity = (next_tensordict.get(key) for key in self.in_keys)
        reward = self.reward_fn(position, velocity).unsqueeze(-1).to(self._dtype)
        next_tensordict.set(self.out_keys[0], reward)
        return next_tensordict

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.reward_fn})"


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


def policy_observation(obs: str, position_scale: float) -> Compose:
    """The policy input ``observation``: the task entries of ``obs``, scaled.

    Position is divided by ``position_scale`` (the arena half-width maps the
    arena to [-1, 1]); heading is already (cos, sin).
    """
    keys = OBSERVATION_KEYS[obs]
    scaled = "position_scaled"
    scale = torch.full((2,), 1.0 / position_scale)
    return Compose(
        ObservationNorm(
            loc=torch.zeros(2),
            scale=scale,
            in_keys=["position"],
            out_keys=[scaled],
            standard_normal=False,
        ),
        CatTensors(
            in_keys=[scaled if key == "position" else key for key in keys],
            out_key=POLICY_OBSERVATION_KEY,
            del_keys=False,
            sort=False,
        ),
    )
