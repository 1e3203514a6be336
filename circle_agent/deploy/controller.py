"""The exported policy as a controller: pose in, ``(v, omega)`` out, with numpy and
onnxruntime only.

``python -m circle_agent.export`` writes the greedy policy (``policy.onnx``: observation
``[batch, size]`` float32 -> action index ``[batch]`` int64) and its contract
(``policy.json``): the observation's frame, scale and history, the omega of each action,
the linear speed, the control period and the commanded circle. :class:`CircleController`
makes the observation from ``(x, y, yaw)`` as the training env makes it (the same float32
numbers: the position about the circle's centre times ``1 / position_scale`` in float32,
the heading's cosine and sine), keeps the last ``history`` frames as the env's ``CatFrames``
does (a reset fills them all with the first), and returns the chosen action's command.
:class:`CommandLoop` adds what a robot needs around it: a stop when the pose is stale.
"""

from __future__ import annotations

import json
import math
from collections import deque
from pathlib import Path
from typing import Any

import numpy as np

CONTRACT = "policy.json"
"""The contract's file name in an export dir."""
ENTRIES = ("x", "y", "cos_yaw", "sin_yaw", "radius")
"""The frame entries a pose and the commanded circle give (``radius``: the circle's)."""


def _displacement(stacked: np.ndarray, gain: np.float32) -> np.ndarray:
    # The newest position and the step from the one before, times the gain, as the env.
    older, newer = stacked[0:2], stacked[2:4]
    return np.concatenate([newer, (newer - older) * gain])


FINISHES = {None: lambda stacked, _: stacked, "displacement": _displacement}
"""What turns the stacked frames into the observation, by the contract's ``finish``."""


def yaw_of_quaternion(x: float, y: float, z: float, w: float) -> float:
    """The yaw (rad, about +z) of an orientation quaternion, as odometry gives it."""
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


class CircleController:
    """An exported policy driving the commanded circle: ``step(x, y, yaw) -> (v, omega)``.

    Build it from an export dir (:meth:`from_export`). ``x``, ``y`` are metres and ``yaw``
    radians in the frame the circle is commanded in (the robot's odometry frame on a robot).
    """

    def __init__(self, contract: dict[str, Any], model_path: str | Path) -> None:
        import onnxruntime

        self.contract = contract
        observation = contract["observation"]
        self.frame = list(observation["frame"])
        self.history = int(observation["history"])
        self.goal_conditioned = bool(observation["goal_conditioned"])
        finish = observation.get("finish")
        if "finish" not in observation and observation.get("displacement_gain") is not None:
            finish = "displacement"  # a contract written before the finish had a name
        if finish not in FINISHES:
            raise ValueError(f"observation finish {finish!r} is not one of {sorted(FINISHES)}")
        unknown = set(self.frame) - set(ENTRIES)
        if unknown:
            raise ValueError(f"observation entries {sorted(unknown)} are not ones a pose gives "
                             f"({', '.join(ENTRIES)})")
        self._finish = finish
        gain = observation.get("displacement_gain")
        self._gain = None if gain is None else np.float32(gain)
        # The env multiplies by 1 / position_scale rounded to float32, in float32.
        self._scale = np.float32(1.0 / observation["position_scale"])
        self.omegas = np.asarray(contract["actions"]["omega"], dtype=np.float64)
        self.linear_speed = float(contract["actions"]["linear_speed"])
        self.control_period_s = float(contract["control_period_s"])
        self._frames: deque[np.ndarray] = deque(maxlen=self.history)
        circle = contract["circle"]
        self.command_circle(circle["radius"], circle["center"])
        self._session = onnxruntime.InferenceSession(
            str(model_path), providers=["CPUExecutionProvider"]
        )
        self._input = self._session.get_inputs()[0].name

    @classmethod
    def from_export(cls, path: str | Path) -> CircleController:
        """The controller of an export dir (or of its ``policy.json``)."""
        path = Path(path)
        contract_path = path / CONTRACT if path.is_dir() else path
        contract = json.loads(contract_path.read_text())
        if contract.get("format") != "onnx":
            raise ValueError(f"{contract_path}: format {contract.get('format')!r}, expected onnx")
        return cls(contract, contract_path.parent / contract["model"])

    def command_circle(self, radius: float, center: tuple[float, float] | list[float]) -> None:
        """Drive this circle from now on (a goal-conditioned policy drives any; another
        policy drives the one it was trained on, about a centre it is told here). The
        history starts again, as the greedy rollout's does at a goal switch: frames about
        the old centre would read as a jump."""
        self._goal = np.array([radius, *center], dtype=np.float32)
        self._frames.clear()

    def reset(self) -> None:
        """Forget the history: the next step starts a new episode."""
        self._frames.clear()

    def observation_frame(self, x: float, y: float, yaw: float) -> np.ndarray:
        """One frame of the policy's observation, float32, as the training env makes it:
        the contract's ``frame`` entries, in its order."""
        relative = np.array([x, y], dtype=np.float32) - self._goal[1:3]
        # A goal-conditioned frame is in units of the radius; the others of position_scale.
        scaled = relative / self._goal[0:1] if self.goal_conditioned else relative * self._scale
        heading = np.array([math.cos(yaw), math.sin(yaw)], dtype=np.float32)
        values = dict(zip(ENTRIES, (*scaled, *heading, *(self._goal[0:1] * self._scale)),
                          strict=True))
        return np.array([values[name] for name in self.frame], dtype=np.float32)

    def observe(self, x: float, y: float, yaw: float) -> np.ndarray:
        """The observation ``[size]`` for this pose: the last ``history`` frames, oldest first,
        finished as the contract says (``displacement``: the newest position and its step
        from the previous one)."""
        frame = self.observation_frame(x, y, yaw)
        if not self._frames:
            self._frames.extend([frame] * self.history)
        else:
            self._frames.append(frame)
        return FINISHES[self._finish](np.concatenate(tuple(self._frames)), self._gain)

    def action(self, x: float, y: float, yaw: float) -> int:
        """The greedy action index for this pose (the history moves on by one frame)."""
        observation = self.observe(x, y, yaw)[None]
        return int(self._session.run(None, {self._input: observation})[0][0])

    def step(self, x: float, y: float, yaw: float) -> tuple[float, float]:
        """The command ``(v, omega)`` (m/s, rad/s) for this pose."""
        return self.linear_speed, float(self.omegas[self.action(x, y, yaw)])


class CommandLoop:
    """A controller on a robot's clock: the command for the latest pose, or a stop.

    ``pose(x, y, yaw, stamp_s)`` records each odometry message; ``command(now_s)`` gives
    the controller's ``(v, omega)`` for the newest pose, or ``(0, 0)`` when there is none
    or it is older than ``stale_after_s`` (the history restarts when poses come back).
    """

    def __init__(self, controller: CircleController, stale_after_s: float = 0.5) -> None:
        if stale_after_s <= 0:
            raise ValueError(f"stale_after_s must be > 0 (got {stale_after_s})")
        self.controller, self.stale_after_s = controller, stale_after_s
        self._pose: tuple[float, float, float, float] | None = None
        self._stopped = True

    def pose(self, x: float, y: float, yaw: float, stamp_s: float) -> None:
        self._pose = (x, y, yaw, stamp_s)

    def command(self, now_s: float) -> tuple[float, float]:
        pose = self._pose
        if pose is None or now_s - pose[3] > self.stale_after_s:
            if not self._stopped:
                self.controller.reset()
            self._stopped = True
            return 0.0, 0.0
        self._stopped = False
        return self.controller.step(*pose[:3])
