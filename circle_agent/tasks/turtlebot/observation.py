"""The policy's observation of a TurtleBot: the one function every path calls.

``env.obs`` chooses what the Q network sees: ``xy`` (the report's position)
or ``xy_heading`` (position and the heading's cos and sin). The position is
taken about the commanded centre (``goals.py``; exact for the origin) and
multiplied by ``1 / position_scale`` in float32. A goal-conditioned
observation (``goal.in_observation``) divides it by the commanded radius
instead, a frame in which every circle is the unit circle, and appends the
radius over ``position_scale``, which the policy needs: the turn rate that
holds a circle is ``v / R``. The batched TorchRL env and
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

from circle_agent.tasks.turtlebot.goals import GOAL_KEY

POLICY_OBSERVATION_KEY = "observation"
OBSERVATION_KEYS = {"xy": ("position",), "xy_heading": ("position", "heading")}
"""The task observations that make up each ``env.obs`` choice, in order."""


@dataclass(frozen=True)
class PolicyObservation:
    """``observation = [(position - c) / position_scale, (cos, sin) of heading]``, or,
    ``goal_conditioned``, ``[(position - c) / R, (cos, sin), R / position_scale]`` (float32)."""

    obs: str
    position_scale: float
    goal_conditioned: bool = False

    def __post_init__(self) -> None:
        if self.obs not in OBSERVATION_KEYS:
            raise ValueError(f"obs must be one of {sorted(OBSERVATION_KEYS)} (got {self.obs!r})")

    @property
    def keys(self) -> tuple[str, ...]:
        return OBSERVATION_KEYS[self.obs]

    @property
    def size(self) -> int:
        """Length of the observation vector (2 per entry, 1 for the radius)."""
        return 2 * len(self.keys) + int(self.goal_conditioned)

    @functools.cached_property
    def _scale(self) -> torch.Tensor:
        return torch.tensor(1.0 / self.position_scale, dtype=torch.float32)

    def __call__(
        self, position: torch.Tensor, heading: torch.Tensor, goal: torch.Tensor | None = None
    ) -> torch.Tensor:
        """``[..., size]`` from positions ``[..., 2]`` (m), headings ``[..., 2]`` (cos, sin)
        and goals ``[..., 3]`` (radius, cx, cy; ``None``: the origin, not conditioned)."""
        position = position.to(torch.float32)
        if goal is None:
            if self.goal_conditioned:
                raise ValueError("a goal-conditioned observation needs the goal")
            scaled = position * self._scale
        else:
            goal = goal.to(torch.float32)
            relative = position - goal[..., 1:3]
            radius = goal[..., 0:1]
            scaled = relative / radius if self.goal_conditioned else relative * self._scale
        parts = [scaled]
        if "heading" in self.keys:
            parts.append(heading.to(torch.float32))
        if self.goal_conditioned:
            parts.append(radius * self._scale)
        return parts[0] if len(parts) == 1 else torch.cat(parts, dim=-1)


class PolicyObservationTransform(Transform):
    """Writes ``observation`` from the env's ``position``, ``heading`` and ``goal`` with
    :class:`PolicyObservation`.

    torchrl's ``ObservationNorm`` + ``CatTensors`` compute the same numbers,
    but as a second definition of the observation beside the one that the
    greedy rollout, the policy maps and the Gymnasium face use.
    """

    def __init__(self, observation: PolicyObservation) -> None:
        super().__init__(
            in_keys=["position", "heading", GOAL_KEY], out_keys=[POLICY_OBSERVATION_KEY]
        )
        self.observation = observation

    def _call(self, next_tensordict: TensorDictBase) -> TensorDictBase:
        position, heading, goal = (next_tensordict.get(key) for key in self.in_keys)
        next_tensordict.set(self.out_keys[0], self.observation(position, heading, goal))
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
