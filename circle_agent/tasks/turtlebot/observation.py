"""The policy's observation of a TurtleBot: the one function every path calls.

``env.obs`` chooses what the Q network sees: ``xy`` (the report's position),
``xy_heading`` (position and the heading's cos and sin), ``xy_history``
(the last ``env.history`` positions, oldest first, and no heading: the
report's sensor with a memory, from which the heading can be read) or
``xy_displacement`` (the position and the step from the previous one over
``linear_speed * control_timestep``: from positions alone, the cos and sin of
the direction the robot drove in). The position is
taken about the commanded centre (``goals.py``; exact for the origin) and
multiplied by ``1 / position_scale`` in float32. A goal-conditioned
observation (``goal.in_observation``) divides it by the commanded radius
instead, a frame in which every circle is the unit circle, and appends the
radius over ``position_scale``, which the policy needs: the turn rate that
holds a circle is ``v / R``. The batched TorchRL env and
the ``DMControlWrapper`` env (through :class:`PolicyObservationTransform`),
the greedy MuJoCo rollout, the policy maps and the Gymnasium face all call
:class:`PolicyObservation`, so they feed the network the same numbers. It
makes one frame; the TorchRL env stacks ``history`` frames with torchrl's
``CatFrames``, and the paths that step without TorchRL with
:class:`FrameHistory`, which keeps them as ``CatFrames`` does; then
:meth:`PolicyObservation.finish` turns the stacked frames into the observation
(the displacement of ``xy_displacement``; the stack itself for the others).
"""

from __future__ import annotations

import functools
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from typing import TypeVar

import numpy as np
import torch
from tensordict import TensorDictBase
from torchrl.data import Composite, Unbounded
from torchrl.envs import Transform

from circle_agent.tasks.turtlebot.goals import GOAL_KEY

POLICY_OBSERVATION_KEY = "observation"
OBSERVATION_KEYS = {
    "xy": ("position",),
    "xy_heading": ("position", "heading"),
    "xy_history": ("position",),
    "xy_displacement": ("position",),
}
"""The task observations that make up each ``env.obs`` choice's frame, in order."""
Array = TypeVar("Array", np.ndarray, torch.Tensor)
HISTORY_OBS = "xy_history"
"""The ``env.obs`` choice whose observation is several frames."""
DISPLACEMENT_OBS = "xy_displacement"
"""The ``env.obs`` choice made from the last two positions (:meth:`PolicyObservation.finish`)."""


def displacement_gain(position_scale: float, linear_speed: float, control_timestep: float) -> float:
    """The factor that turns the step between two scaled positions into units of a step
    of the robot: ``position_scale / (linear_speed * control_timestep)``."""
    return position_scale / (linear_speed * control_timestep)


@dataclass(frozen=True)
class PolicyObservation:
    """``observation = [(position - c) / position_scale, (cos, sin) of heading]``, or,
    ``goal_conditioned``, ``[(position - c) / R, (cos, sin), R / position_scale]`` (float32)."""

    obs: str
    position_scale: float
    goal_conditioned: bool = False
    history: int = 1
    """Frames stacked (``obs="xy_history"``; 2 for ``xy_displacement``; 1 for the others)."""
    displacement_gain: float | None = None
    """``xy_displacement``: :func:`displacement_gain` of the task."""

    @staticmethod
    def frames_for(obs: str, history: int) -> int:
        """Frames stacked for ``env.obs=obs`` with ``env.history=history``."""
        return {HISTORY_OBS: history, DISPLACEMENT_OBS: 2}.get(obs, 1)

    @classmethod
    def of(
        cls,
        obs: str,
        position_scale: float,
        *,
        history: int,
        linear_speed: float,
        control_timestep: float,
        goal_conditioned: bool = False,
    ) -> PolicyObservation:
        """The observation of ``env.obs=obs`` for a task with these settings: its frames
        (:meth:`frames_for`) and, for ``xy_displacement``, its :func:`displacement_gain`."""
        gain = None
        if obs == DISPLACEMENT_OBS:
            gain = displacement_gain(position_scale, linear_speed, control_timestep)
        return cls(obs, position_scale, goal_conditioned, cls.frames_for(obs, history), gain)

    def __post_init__(self) -> None:
        if self.obs not in OBSERVATION_KEYS:
            raise ValueError(f"obs must be one of {sorted(OBSERVATION_KEYS)} (got {self.obs!r})")
        if self.obs == DISPLACEMENT_OBS:
            if self.history != 2 or self.displacement_gain is None:
                raise ValueError(f"obs={DISPLACEMENT_OBS!r} stacks 2 frames and needs its gain")
        elif self.history < 1 or (self.history > 1 and self.obs != HISTORY_OBS):
            raise ValueError(f"history must be 1, or >= 1 with obs={HISTORY_OBS!r}")
        if self.history > 1 and self.goal_conditioned:
            # HER recomputes observations about other goals from one state.
            raise ValueError("a goal-conditioned observation has no history")

    @property
    def keys(self) -> tuple[str, ...]:
        return OBSERVATION_KEYS[self.obs]

    @property
    def frame_size(self) -> int:
        """Length of one frame (2 per entry, 1 for the radius)."""
        return 2 * len(self.keys) + int(self.goal_conditioned)

    @property
    def size(self) -> int:
        """Length of the observation the network sees: ``history`` frames."""
        return self.frame_size * self.history

    @functools.cached_property
    def _scale(self) -> float:
        # 1 / position_scale rounded to float32: a weak scalar to torch and to NumPy alike.
        return float(np.float32(1.0 / self.position_scale))

    def __call__(self, position: Array, heading: Array, goal: Array | None = None) -> Array:
        """One frame ``[..., frame_size]`` from positions ``[..., 2]`` (m), headings
        ``[..., 2]`` (cos, sin) and goals ``[..., 3]`` (radius, cx, cy; ``None``: the
        origin, not conditioned): torch tensors, or NumPy arrays (the paths that step
        without TorchRL), which give the same float32 numbers (only ``-``, ``*``,
        ``/`` and joins)."""
        position = _float32(position)
        if goal is None:
            if self.goal_conditioned:
                raise ValueError("a goal-conditioned observation needs the goal")
            scaled = position * self._scale
        else:
            goal = _float32(goal)
            relative = position - goal[..., 1:3]
            radius = goal[..., 0:1]
            scaled = relative / radius if self.goal_conditioned else relative * self._scale
        parts = [scaled]
        if "heading" in self.keys:
            parts.append(_float32(heading))
        if self.goal_conditioned:
            parts.append(radius * self._scale)
        if len(parts) == 1:
            return parts[0]
        if isinstance(scaled, torch.Tensor):
            return torch.cat(parts, dim=-1)
        return np.concatenate(parts, axis=-1)

    @functools.cached_property
    def _gain(self) -> float:
        # The gain rounded to float32, as the scale: a weak scalar to torch and NumPy alike.
        return float(np.float32(self.displacement_gain))

    def finish(self, stacked: Array) -> Array:
        """The observation from the stacked frames ``[..., size]``, oldest first: for
        ``xy_displacement`` ``[p_t, gain * (p_t - p_(t-1))]`` (float32), else ``stacked``."""
        if self.obs != DISPLACEMENT_OBS:
            return stacked
        older, newer = stacked[..., 0:2], stacked[..., 2:4]
        step = (newer - older) * self._gain
        if isinstance(stacked, torch.Tensor):
            return torch.cat([newer, step], dim=-1)
        return np.concatenate([newer, step], axis=-1)


def _float32(values: Array) -> Array:
    """``values`` as float32, a tensor or a NumPy array as given."""
    if isinstance(values, torch.Tensor):
        return values.to(torch.float32)
    return np.asarray(values, dtype=np.float32)


class FrameHistory:
    """The last ``length`` frames, oldest first, joined on the last dim, kept as torchrl's
    ``CatFrames(padding="same")`` keeps them: a reset fills every slot with its frame.

    For the paths that step one robot without TorchRL (the greedy rollout, the
    Gymnasium face); ``CatFrames`` needs a TorchRL env to hold its buffer.
    """

    def __init__(
        self, length: int, finish: Callable[[torch.Tensor], torch.Tensor] | None = None
    ) -> None:
        self._frames: deque[torch.Tensor] = deque(maxlen=length)
        self._finish = finish  # PolicyObservation.finish: the stack to the observation

    def reset(self, frame: torch.Tensor) -> torch.Tensor:
        self._frames.extend([frame] * self._frames.maxlen)
        return self.observation()

    def push(self, frame: torch.Tensor) -> torch.Tensor:
        self._frames.append(frame)
        return self.observation()

    def observation(self) -> torch.Tensor:
        if self._frames.maxlen == 1:  # no history: the frame itself, no copy
            return self._frames[0]
        stacked = torch.cat(tuple(self._frames), dim=-1)
        return stacked if self._finish is None else self._finish(stacked)


class PolicyObservationTransform(Transform):
    """Writes one frame of ``observation`` from the env's ``position``, ``heading`` and
    ``goal`` with :class:`PolicyObservation` (``CatFrames`` after it stacks the history).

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
            (*observation_spec.shape, self.observation.frame_size),
            dtype=torch.float32,
            device=observation_spec.device,
        )
        return observation_spec

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.observation})"


class FinishObservation(Transform):
    """``observation`` after ``CatFrames`` made into the policy's observation by
    :meth:`PolicyObservation.finish` (``xy_displacement``); the shape stays."""

    def __init__(self, observation: PolicyObservation) -> None:
        super().__init__(in_keys=[POLICY_OBSERVATION_KEY], out_keys=[POLICY_OBSERVATION_KEY])
        self.observation = observation

    def _call(self, next_tensordict: TensorDictBase) -> TensorDictBase:
        key = self.in_keys[0]
        next_tensordict.set(key, self.observation.finish(next_tensordict.get(key)))
        return next_tensordict

    def _reset(self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase):
        return self._call(tensordict_reset)
