"""The policy's observation of a TurtleBot: the one function every path calls.

``env.obs`` chooses what the Q network sees: ``xy`` (the report's position)
or ``xy_heading`` (position and the heading's cos and sin). The position is
multiplied by ``1 / position_scale`` in float32. The batched TorchRL env and
the ``DMControlWrapper`` env (through :class:`PolicyObservationTransform`),
the greedy MuJoCo rollout, the policy maps and the Gymnasium face all call
:class:`PolicyObservation`, so they feed the network the same numbers.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import torch
from tensordict import TensorDictBase
from torchrl.data import Composite, Unbounded
from torchrl.envs import Transform

POLICY_OBSERVATION_KEY = "observation"
OBSERVATION_KEYS = {"xy": ("position",), "xy_heading": ("position", "heading")}
"""The task observations that make up each ``env.obs`` choice, in order."""


@dataclass(frozen=True)
class PolicyObservation:
    """``observation = [position / position_scale, (cos, sin) of heading]`` (float32)."""

    obs: str
    position_scale: float

    def __post_init__(self) -> None:
        if self.obs not in OBSERVATION_KEYS:
            raise ValueError(f"obs must be one of {sorted(OBSERVATION_KEYS)} (got {self.obs!r})")

    @property
    def keys(self) -> tuple[str, ...]:
        return OBSERVATION_KEYS[self.obs]

    @property
    def size(self) -> int:
        """Length of the observation vector (2 per entry)."""
        return 2 * len(self.keys)

    @functools.cached_property
    def _scale(self) -> torch.Tensor:
        return torch.tensor(1.0 / self.position_scale, dtype=torch.float32)

    def __call__(self, position: torch.Tensor, heading: torch.Tensor) -> torch.Tensor:
        """``[..., size]`` from positions ``[..., 2]`` (m) and headings ``[..., 2]`` (cos, sin)."""
        scaled = position.to(torch.float32) * self._scale
        if "heading" not in self.keys:
            return scaled
        return torch.cat([scaled, heading.to(torch.float32)], dim=-1)


class PolicyObservationTransform(Transform):
    """Writes ``observation`` from the env's ``position`` and ``heading`` with
    :class:`PolicyObservation`.

    torchrl's ``ObservationNorm`` + ``CatTensors`` compute the same numbers,
    but as a second definition of the observation beside the one that the
    greedy rollout, the policy maps and the Gymnasium face use.
    """

    def __init__(self, observation: PolicyObservation) -> None:
        super().__init__(in_keys=["position", "heading"], out_keys=[POLICY_OBSERVATION_KEY])
        self.observation = observation

    def _call(self, next_tensordict: TensorDictBase) -> TensorDictBase:
        position, heading = (next_tensordict.get(key) for key in self.in_keys)
        next_tensordict.set(self.out_keys[0], self.observation(position, heading))
        return next_tensordict

    def _reset(self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase):
        return self._call(tensordict_reset)

    def transform_observation_spec(self, observation_spec: Composite) -> Composite:
        observation_spec[self.out_keys[0]] = Unbounded(
            (*observation_spec.shape, self.observation.size),
            dtype=torch.float32,
            device=observation_spec.device,
        )
        return observation_spec

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.observation})"
