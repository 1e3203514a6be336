"""The policy's observation of a TurtleBot: named signals, selected per ``env.obs``.

The robot's state is a dict of named signals, made once per step by the step path
(``domain.CircleTask.get_observation``: ``position``, ``heading`` (cos, sin),
``velocity``, ``goal``). :data:`SIGNALS` says how a frame shows each one, and
:data:`OBSERVATION_MODES` declares each ``env.obs`` choice: the signals of one frame,
in order, how many frames are stacked, and what turns the stack into the observation.
A new mode is one entry there; the env, the evaluations, the Gymnasium face, the
export contract and the exported controller read the declaration.

A position is taken about the commanded centre (``goals.py``; exact for the origin)
and multiplied by ``1 / position_scale`` in float32. A goal-conditioned observation
(``goal.in_observation``) divides it by the commanded radius instead, a frame in which
every circle is the unit circle, and appends the radius over ``position_scale``, which
the policy needs: the turn rate that holds a circle is ``v / R``. The batched TorchRL
env and the ``DMControlWrapper`` env (through ``env.PolicyObservationTransform``), the
greedy MuJoCo rollout, the policy maps, HER's relabelling and the Gymnasium face all
call :class:`PolicyObservation`, so they feed the network the same numbers. It makes one
frame; the TorchRL env stacks the frames with torchrl's ``CatFrames``, and the paths
that step without TorchRL with :class:`FrameHistory`, which keeps them as ``CatFrames``
does; then :meth:`PolicyObservation.finish` turns the stacked frames into the
observation (the stack itself, or the displacement of ``xy_displacement``).
"""

from __future__ import annotations

import functools
from collections import deque
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import TypeVar

import numpy as np
import torch

from circle_agent.tasks.turtlebot.goals import GOAL_KEY

POLICY_OBSERVATION_KEY = "observation"
Array = TypeVar("Array", np.ndarray, torch.Tensor)


@dataclass(frozen=True)
class Signal:
    """How a frame shows one named signal of the robot's state."""

    entries: tuple[str, ...]
    """Its entries in a frame, by name (the export contract's ``frame``)."""
    position: bool = False
    """A position (m): taken about the commanded centre and scaled (see the module)."""
    bound: float | None = None
    """The largest magnitude of an entry (the Gymnasium space); ``None``: a position's,
    twice the arena's half width over ``position_scale``."""


SIGNALS = {
    "position": Signal(("x", "y"), position=True),
    "heading": Signal(("cos_yaw", "sin_yaw"), bound=1.0),
}
"""The signals an observation may select, by their key in the robot's state."""

DISPLACEMENT = "displacement"
"""The finish ``[p_t, gain * (p_t - p_(t-1))]`` of two stacked position frames, ``gain`` =
:func:`displacement_gain`: from positions alone, the cos and sin of the direction the
robot drove in (a step over ``v * dt`` is 1 at speed ``v``)."""


@dataclass(frozen=True)
class ObservationMode:
    """One ``env.obs`` choice."""

    signals: tuple[str, ...]
    """The signals of one frame (keys of :data:`SIGNALS`), in order."""
    frames: int | None = 1
    """Frames stacked, oldest first; ``None``: ``env.history``."""
    finish: str | None = None
    """What makes the stack the observation: ``None`` (the stack) or :data:`DISPLACEMENT`."""


OBSERVATION_MODES = {
    "xy": ObservationMode(("position",)),  # the report's
    "xy_heading": ObservationMode(("position", "heading")),
    "xy_history": ObservationMode(("position",), frames=None),  # the heading left to read
    # the last env.history poses: what a delayed command did shows in them
    "xy_heading_history": ObservationMode(("position", "heading"), frames=None),
    "xy_displacement": ObservationMode(("position",), frames=2, finish=DISPLACEMENT),
}
"""The ``env.obs`` choices (``config.Observation``, the schema's enum, is made from their names)."""


def displacement_gain(position_scale: float, linear_speed: float, control_timestep: float) -> float:
    """The factor that turns the step between two scaled positions into units of a step
    of the robot: ``position_scale / (linear_speed * control_timestep)``."""
    return position_scale / (linear_speed * control_timestep)


@dataclass(frozen=True)
class PolicyObservation:
    """One frame: ``env.obs``'s signals in order (a position as ``(position - c) /
    position_scale``, or ``goal_conditioned`` ``(position - c) / R`` with ``R /
    position_scale`` appended), float32; ``history`` frames stacked and finished."""

    obs: str
    position_scale: float
    goal_conditioned: bool = False
    history: int = 1
    """Frames stacked (the mode's ``frames``, or ``env.history`` where it takes it)."""
    displacement_gain: float | None = None
    """A :data:`DISPLACEMENT` finish's :func:`displacement_gain`."""

    @staticmethod
    def frames_for(obs: str, history: int) -> int:
        """Frames stacked for ``env.obs=obs`` with ``env.history=history``."""
        frames = OBSERVATION_MODES[obs].frames
        return history if frames is None else frames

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
        (:meth:`frames_for`) and, for a :data:`DISPLACEMENT` finish, its gain."""
        if obs not in OBSERVATION_MODES:
            raise ValueError(f"obs must be one of {sorted(OBSERVATION_MODES)} (got {obs!r})")
        gain = None
        if OBSERVATION_MODES[obs].finish == DISPLACEMENT:
            gain = displacement_gain(position_scale, linear_speed, control_timestep)
        return cls(obs, position_scale, goal_conditioned, cls.frames_for(obs, history), gain)

    def __post_init__(self) -> None:
        if self.obs not in OBSERVATION_MODES:
            raise ValueError(f"obs must be one of {sorted(OBSERVATION_MODES)} (got {self.obs!r})")
        mode = self.mode
        if mode.frames is not None and self.history != mode.frames:
            raise ValueError(f"obs={self.obs!r} stacks {mode.frames} frame(s) (got {self.history})")
        if self.history < 1:
            raise ValueError(f"history must be >= 1 (got {self.history})")
        displaces = mode.signals == ("position",) and self.displacement_gain is not None
        if mode.finish == DISPLACEMENT and not displaces:
            raise ValueError(f"obs={self.obs!r}: a displacement of positions needs its gain")
        if self.history > 1 and self.goal_conditioned:
            # HER recomputes observations about other goals from one state.
            raise ValueError("a goal-conditioned observation has no history")

    @property
    def mode(self) -> ObservationMode:
        return OBSERVATION_MODES[self.obs]

    @property
    def signals(self) -> tuple[str, ...]:
        """The signals of a frame, in order."""
        return self.mode.signals

    @property
    def entries(self) -> list[str]:
        """The names of a frame's entries, in order (``radius``: the goal's)."""
        names = [name for signal in self.signals for name in SIGNALS[signal].entries]
        return names + ["radius"] * self.goal_conditioned

    @property
    def frame_size(self) -> int:
        return len(self.entries)

    @property
    def size(self) -> int:
        """Length of the observation the network sees: ``history`` frames."""
        return self.frame_size * self.history

    @property
    def stacked_positions(self) -> int | None:
        """Frames of positions alone that the network sees stacked (for a first layer that
        takes their differences, ``network.difference_gain``); ``None``: it sees none."""
        stacked = self.signals == ("position",) and self.mode.finish is None
        return self.history if stacked and not self.goal_conditioned else None

    def bounds(self, arena_half_width: float) -> np.ndarray:
        """The largest magnitude of each entry of the observation ``[size]``."""
        reach = 2 * arena_half_width / self.position_scale
        frame = [SIGNALS[signal].bound or reach for signal in self.signals
                 for _ in SIGNALS[signal].entries]
        frame += [reach] * self.goal_conditioned
        if self.mode.finish == DISPLACEMENT:  # a step over v * dt: 1 for a robot at speed v
            return np.array(frame + [2.0] * len(frame))
        return np.array(frame * self.history)

    @functools.cached_property
    def _scale(self) -> float:
        # 1 / position_scale rounded to float32: a weak scalar to torch and to NumPy alike.
        return float(np.float32(1.0 / self.position_scale))

    def __call__(self, state: Mapping[str, Array]) -> Array:
        """One frame ``[..., frame_size]`` from the robot's state: this mode's signals
        (``position`` ``[..., 2]`` in m, ``heading`` ``[..., 2]`` (cos, sin)) and the
        ``goal`` ``[..., 3]`` (radius, cx, cy; absent or ``None``: the origin, not
        conditioned): torch tensors, or NumPy arrays (the paths that step without
        TorchRL), which give the same float32 numbers (only ``-``, ``*``, ``/`` and
        joins)."""
        goal = state.get(GOAL_KEY)
        if goal is None and self.goal_conditioned:
            raise ValueError("a goal-conditioned observation needs the goal")
        if goal is not None:
            goal = _float32(goal)
        parts = []
        for signal in self.signals:
            values = _float32(state[signal])
            if SIGNALS[signal].position:
                values = self._scaled(values, goal)
            parts.append(values)
        if self.goal_conditioned:
            parts.append(goal[..., 0:1] * self._scale)
        if len(parts) == 1:
            return parts[0]
        if isinstance(parts[0], torch.Tensor):
            return torch.cat(parts, dim=-1)
        return np.concatenate(parts, axis=-1)

    def _scaled(self, position: Array, goal: Array | None) -> Array:
        if goal is None:
            return position * self._scale
        relative = position - goal[..., 1:3]
        return relative / goal[..., 0:1] if self.goal_conditioned else relative * self._scale

    @functools.cached_property
    def _gain(self) -> float:
        # The gain rounded to float32, as the scale: a weak scalar to torch and NumPy alike.
        return float(np.float32(self.displacement_gain))

    def finish(self, stacked: Array) -> Array:
        """The observation from the stacked frames ``[..., size]``, oldest first: for a
        :data:`DISPLACEMENT` finish ``[p_t, gain * (p_t - p_(t-1))]`` (float32), else
        ``stacked``."""
        if self.mode.finish != DISPLACEMENT:
            return stacked
        older, newer = stacked[..., 0:2], stacked[..., 2:4]
        step = (newer - older) * self._gain
        if isinstance(stacked, torch.Tensor):
            return torch.cat([newer, step], dim=-1)
        return np.concatenate([newer, step], axis=-1)

    def contract(self) -> dict:
        """The observation as an exported controller rebuilds it (``policy.json``)."""
        return {
            "mode": self.obs,
            "frame": self.entries,
            "history": self.history,
            "size": self.size,
            "position_scale": float(self.position_scale),
            "goal_conditioned": self.goal_conditioned,
            "finish": self.mode.finish,
            "displacement_gain": self.displacement_gain,
        }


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
