"""What a real TurtleBot does that the simulator does not, as perturbations of a greedy rollout.

A :class:`Perturbation` changes the evaluation rollout's own step path
(:class:`~.greedy_rollout.GreedyRollout`) at three places:

* what the policy senses: Gaussian noise on the position (m) and the heading
  (rad), and odometry drift, a bias on the sensed position that grows by
  ``drift`` metres per 1,000 steps in a direction drawn once per rollout; the
  metrics use the true positions;
* what the robot is commanded: the omega chosen ``delay`` control steps ago
  (plus a uniform ``0..random_delay`` more per step), then wheel slip, the omega
  scaled by ``1 + slip`` and noised by ``slip_noise`` (rad/s) per step;
* the robot itself: a linear speed ``1 + speed_error`` times the configured one,
  and another control period (``control_timestep``, a multiple of the physics step).

:data:`SWEEP` names each perturbation at several strengths, the table that
``python -m circle_agent.evaluate checkpoint=RUN robustness=true`` drives.
"""

from __future__ import annotations

import collections
from dataclasses import dataclass
from typing import Any

import numpy as np


@dataclass(frozen=True)
class Perturbation:
    """One setting of every perturbation, by where it acts; the defaults perturb nothing.

    What the policy senses: ``position_noise`` and ``heading_noise``, the standard
    deviations of Gaussian noise on the sensed position (m, per axis) and heading
    (rad); ``drift``, the growth of the sensed position's bias (m per 1,000 steps).
    What the robot is commanded: ``delay`` control steps between the policy's choice
    and the command, ``random_delay`` at most this many more (uniform, per step); the
    robot turns at ``1 + slip`` times the commanded omega plus Gaussian noise of
    ``slip_noise`` (rad/s). The robot: it drives at ``1 + speed_error`` times the
    configured linear speed, every ``control_timestep`` seconds (a multiple of the
    physics step; ``None``: the config's).
    """

    position_noise: float = 0.0
    heading_noise: float = 0.0
    drift: float = 0.0

    delay: int = 0
    random_delay: int = 0
    slip: tuple[float, float] = (0.0, 0.0)
    """``(slip, slip_noise)``."""

    speed_error: float = 0.0
    control_timestep: float | None = None

    def robot_kwargs(self, kwargs: dict[str, Any]) -> dict[str, Any]:
        """The evaluation robot's keyword arguments with this speed and control period."""
        changed = dict(kwargs, linear_speed=kwargs["linear_speed"] * (1.0 + self.speed_error))
        if self.control_timestep is not None:
            changed["control_timestep"] = self.control_timestep
        return changed

    def start(self, seed: int) -> PerturbedSteps:
        """The per-rollout state (noise draws, the delay line, the drift's direction)."""
        return PerturbedSteps(self, np.random.default_rng(seed))


class PerturbedSteps:
    """A :class:`Perturbation` applied along one rollout."""

    def __init__(self, perturbation: Perturbation, rng: np.random.Generator) -> None:
        self.p, self.rng = perturbation, rng
        angle = rng.uniform(0.0, 2.0 * np.pi)
        self._drift = perturbation.drift / 1000.0 * np.array([np.cos(angle), np.sin(angle)])
        self._queue: collections.deque[float] = collections.deque()
        self._step = 0

    def sensed(self, position: np.ndarray, heading: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The position ``[2]`` and heading (cos, sin) ``[2]`` the policy sees at this step."""
        p = self.p
        position = position + self._drift * self._step
        if p.position_noise:
            position = position + self.rng.normal(0.0, p.position_noise, 2)
        if p.heading_noise:
            yaw = np.arctan2(heading[1], heading[0]) + self.rng.normal(0.0, p.heading_noise)
            heading = np.array([np.cos(yaw), np.sin(yaw)])
        return position, heading

    def commanded(self, omega: float) -> float:
        """The omega the robot gets when the policy chooses ``omega`` now."""
        p = self.p
        self._step += 1
        self._queue.append(omega)
        lag = p.delay + (int(self.rng.integers(0, p.random_delay + 1)) if p.random_delay else 0)
        while len(self._queue) > lag + 1:
            self._queue.popleft()
        # Until the line is full the robot gets the oldest command it has (the first).
        scale, noise = p.slip
        applied = self._queue[0] * (1.0 + scale)
        if noise:
            applied = applied + self.rng.normal(0.0, noise)
        return float(applied)


def _sweep(name: str, values: list[Any], unit: str) -> list[tuple[str, Perturbation]]:
    return [(f"{value:g} {unit}".strip(), Perturbation(**{name: value})) for value in values]


SWEEP: dict[str, list[tuple[str, Perturbation]]] = {
    "position noise": _sweep("position_noise", [0.05, 0.1, 0.25, 0.5, 1.0], "m"),
    "heading noise": _sweep("heading_noise", [0.1, 0.2, 0.4, 0.6, 1.0], "rad"),
    "odometry drift": _sweep("drift", [0.1, 0.25, 0.5, 1.0, 2.0], "m / 1000 steps"),
    "action delay": _sweep("delay", [1, 2, 3, 5, 10], "steps"),
    "random delay": _sweep("random_delay", [1, 2, 3, 5], "steps at most"),
    "speed error": _sweep("speed_error", [-0.33, -0.1, 0.1, 0.33], ""),
    "wheel slip": [
        (f"x{1 + s:g}, noise {n:g} rad/s", Perturbation(slip=(s, n)))
        for s, n in ((-0.2, 0.0), (0.2, 0.0), (0.0, 0.1), (-0.2, 0.2), (0.0, 0.3))
    ],
    "control period": _sweep("control_timestep", [0.05, 0.2, 0.3], "s"),
}
"""Each named perturbation at the strengths the robustness table drives."""


SENSED = frozenset({"position_noise", "heading_noise", "drift"})
"""The ``env.randomize`` strengths that change what the policy senses, not the robot."""


class Randomization:
    """``env.randomize``: the perturbations of :class:`Perturbation` on the batched training
    robots, each robot drawing its own with every episode (domain randomisation).

    At a robot's reset it draws, uniformly up to the configured strengths, the standard
    deviations of its position and heading noise, its drift's rate (and a direction), its
    delay in control steps, its speed factor ``1 + u`` and its turn factor ``1 + u`` (``u``
    in ``[-s, s]``). Each step then draws the noises. :meth:`commanded` turns the policy's
    omegas into the ones the robots get, :meth:`sensed` the true positions and headings
    into the ones the policy sees; the reward pays the true state, and the robots drive
    at :attr:`speed` times the configured speed. A strength left out draws nothing.
    """

    def __init__(self, strengths: dict[str, float], num_robots: int, seed: int | None) -> None:
        self.strengths = {name: float(value) for name, value in strengths.items()}
        self.num_robots = n = int(num_robots)
        self.rng = np.random.default_rng(seed)
        self.position_std, self.heading_std = np.zeros(n), np.zeros(n)
        self.drift_per_step = np.zeros((n, 2))
        self.delay = np.zeros(n, dtype=np.int64)
        self.speed, self.turn = np.ones(n), np.ones(n)
        self.steps = np.zeros(n)
        self._line = np.zeros((n, int(self.strengths.get("delay", 0)) + 1))
        """The last commands of each robot, newest last; a reset robot's line fills with
        its first command (it gets the oldest it has, as :class:`PerturbedSteps`)."""
        self._fresh = np.ones(n, dtype=bool)
        self.reset()

    def seed(self, seed: int | None) -> None:
        self.rng = np.random.default_rng(seed)

    def _up_to(self, name: str, k: int) -> np.ndarray | None:
        strength = self.strengths.get(name)
        return None if strength is None else self.rng.uniform(0.0, strength, k)

    def _around_one(self, name: str, k: int) -> np.ndarray | None:
        strength = self.strengths.get(name)
        return None if strength is None else 1.0 + self.rng.uniform(-strength, strength, k)

    def reset(self, robots: np.ndarray | None = None) -> None:
        """New draws for ``robots`` (indices; ``None``: all), whose episodes start now."""
        robots = np.arange(self.num_robots) if robots is None else np.asarray(robots)
        k = len(robots)
        for target, values in (
            (self.position_std, self._up_to("position_noise", k)),
            (self.heading_std, self._up_to("heading_noise", k)),
            (self.speed, self._around_one("speed_error", k)),
            (self.turn, self._around_one("slip", k)),
        ):
            if values is not None:
                target[robots] = values
        rate = self._up_to("drift", k)
        if rate is not None:
            angle = self.rng.uniform(0.0, 2.0 * np.pi, k)
            self.drift_per_step[robots] = (rate / 1000.0)[:, None] * np.column_stack(
                (np.cos(angle), np.sin(angle))
            )
        if "delay" in self.strengths:
            self.delay[robots] = self.rng.integers(0, int(self.strengths["delay"]) + 1, k)
        self.steps[robots] = 0.0
        self._fresh[robots] = True

    def commanded(self, omega: np.ndarray) -> np.ndarray:
        """The omegas ``[N]`` the robots get when the policy chooses ``omega`` ``[N]`` now:
        each robot's command ``delay`` steps ago, times its turn factor, plus noise."""
        omega = np.asarray(omega, dtype=np.float64).reshape(self.num_robots)
        line = self._line
        line[:, :-1] = line[:, 1:]
        line[:, -1] = omega
        line[self._fresh] = omega[self._fresh, None]
        self._fresh[:] = False
        applied = line[np.arange(self.num_robots), line.shape[1] - 1 - self.delay] * self.turn
        noise = self.strengths.get("slip_noise")
        if noise is not None:
            applied = applied + self.rng.normal(0.0, noise, self.num_robots)
        self.steps += 1.0
        return applied

    def sensed(self, position: np.ndarray, heading: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """What the policy senses of the true positions ``[N, 2]`` and headings (cos, sin)
        ``[N, 2]``: the drift's bias and the position noise, the heading noise."""
        n = self.num_robots
        if "drift" in self.strengths:
            position = position + self.drift_per_step * self.steps[:, None]
        if "position_noise" in self.strengths:
            position = position + self.rng.normal(0.0, 1.0, (n, 2)) * self.position_std[:, None]
        if "heading_noise" in self.strengths:
            yaw = np.arctan2(heading[:, 1], heading[:, 0])
            yaw = yaw + self.rng.normal(0.0, 1.0, n) * self.heading_std
            heading = np.column_stack((np.cos(yaw), np.sin(yaw)))
        return position, heading
