"""TurtleBot circle domain: a dm_control task on the MJCF model ``turtlebot.xml``.

The robot drives at a constant linear speed; the action is the commanded
angular velocity omega (rad/s). The task turns (v, omega) into wheel speeds
with the differential-drive model, so MuJoCo's contact physics, not a
kinematic shortcut, moves the robot. Episodes start at the origin and end
(discount 0) when the robot leaves the square workspace; the time limit
truncates them (discount 1).

Written in the shape of ``dm_control/suite/point_mass.py``: a ``Physics``
subclass with named read-outs, a ``base.Task`` subclass, and ``load()``.
"""

from __future__ import annotations

import collections
import dataclasses
import functools
import math
import os
import pathlib

# Rendering stays off unless asked for (MUJOCO_GL=egl or osmesa): otherwise
# dm_control probes GLFW at import and warns on machines without a display.
os.environ.setdefault("MUJOCO_GL", "disable")

import numpy as np
from dm_control import mjcf, mujoco
from dm_control.rl import control
from dm_control.suite import base
from dm_env import specs

from circle_agent.rewards import CircleReward, InverseErrorReward

_XML_PATH = pathlib.Path(__file__).with_name("turtlebot.xml")

WHEEL_RADIUS = 0.033
"""TurtleBot3 Burger wheel radius (m)."""
WHEEL_SEPARATION = 0.160
"""TurtleBot3 Burger distance between the wheel contact points (m)."""

DEFAULT_LINEAR_SPEED = 0.3
DEFAULT_RADIUS = 3.0
DEFAULT_ARENA_HALF_WIDTH = 10.0
DEFAULT_CONTROL_TIMESTEP = 0.1
DEFAULT_PHYSICS_TIMESTEP = 0.01
DEFAULT_MAX_STEPS = 5000
DEFAULT_OMEGA_RANGE = (-1.0, 1.0)
_RING_SEGMENTS = 96


def default_reward(radius: float = DEFAULT_RADIUS) -> CircleReward:
    """The task's own reward: the report's final choice (Fig. 3c)."""
    return InverseErrorReward(radius=radius, cap=2.0, floor=0.3)


def get_model(radius: float = DEFAULT_RADIUS) -> mjcf.RootElement:
    """The MJCF model with the target circle of ``radius`` drawn on the floor."""
    model = mjcf.from_path(str(_XML_PATH))
    half_length = math.pi * radius / _RING_SEGMENTS
    for index in range(_RING_SEGMENTS):
        angle = 2 * math.pi * (index + 0.5) / _RING_SEGMENTS
        model.worldbody.add(
            "geom",
            name=f"target_ring_{index}",
            dclass=model.default.find("default", "visual"),
            type="capsule",
            material="target",
            size=[0.03, half_length],
            pos=[radius * math.cos(angle), radius * math.sin(angle), 0.003],
            # Capsules lie along their local z; tilt it into the floor plane,
            # tangent to the circle.
            euler=[math.pi / 2, 0.0, angle],
        )
    return model


def load(
    linear_speed: float = DEFAULT_LINEAR_SPEED,
    radius: float = DEFAULT_RADIUS,
    arena_half_width: float = DEFAULT_ARENA_HALF_WIDTH,
    omega_range: tuple[float, float] = DEFAULT_OMEGA_RANGE,
    control_timestep: float = DEFAULT_CONTROL_TIMESTEP,
    physics_timestep: float = DEFAULT_PHYSICS_TIMESTEP,
    max_steps: int | None = DEFAULT_MAX_STEPS,
    random_heading: bool = False,
    reward: CircleReward | None = None,
    random: int | np.random.RandomState | None = None,
) -> control.Environment:
    """Build the circle-driving environment.

    Args:
        linear_speed: constant forward speed v (m/s). With the defaults the
            target circle needs omega = v / R = 0.1 rad/s.
        radius: radius R of the target circle around the origin (m).
        arena_half_width: the episode terminates when |x| or |y| exceeds it (m).
        omega_range: bounds of the commanded angular velocity (rad/s).
        control_timestep: seconds between actions.
        physics_timestep: MuJoCo integration step; the number of substeps per
            action is ``control_timestep / physics_timestep``.
        max_steps: control steps before the episode is truncated; ``None`` for
            no limit (e.g. when a TorchRL ``StepCounter`` truncates instead).
        random_heading: start each episode with a uniformly random heading
            instead of heading 0 (along +x).
        reward: the task's reward; defaults to :func:`default_reward`.
        random: seed or ``RandomState`` for the initial heading.
    """
    model = get_model(radius)
    physics = Physics.from_xml_string(model.to_xml_string(), model.get_assets())
    physics.model.opt.timestep = physics_timestep
    task = CircleTask(
        linear_speed=linear_speed,
        radius=radius,
        arena_half_width=arena_half_width,
        omega_range=omega_range,
        random_heading=random_heading,
        reward=reward,
        random=random,
    )
    n_sub_steps = control.compute_n_steps(control_timestep, physics_timestep)
    # Half a step short of the limit, so that the float division in
    # dm_control's step limit cannot add an extra step.
    time_limit = (
        float("inf") if max_steps is None else (max_steps - 0.5) * n_sub_steps * physics_timestep
    )
    return control.Environment(physics, task, time_limit=time_limit, n_sub_steps=n_sub_steps)


class Physics(mujoco.Physics):
    """Physics with named read-outs of the robot's planar state.

    Indices are looked up once (``_index``): dm_control's named indexing costs
    several microseconds per access, a large share of a 0.1 s control step.
    """

    @functools.cached_property
    def _index(self) -> _RobotIndex:
        model = self.model
        root = model.name2id("root", "joint")
        return _RobotIndex(
            body=model.name2id("robot", "body"),
            qpos=int(model.jnt_qposadr[root]),
            qvel=int(model.jnt_dofadr[root]),
            wheel_qvel=[
                int(model.jnt_dofadr[model.name2id(name, "joint")])
                for name in ("left_wheel", "right_wheel")
            ],
            motors=[model.name2id(name, "actuator") for name in ("left_motor", "right_motor")],
        )

    def robot_position(self) -> np.ndarray:
        """(x, y) of the wheel-axle midpoint in the world frame (m)."""
        return self.data.xpos[self._index.body, :2].copy()

    def robot_heading(self) -> float:
        """Yaw of the robot (rad, in (-pi, pi]), 0 when facing +x."""
        xmat = self.data.xmat[self._index.body]
        # Body x axis in world coordinates is the first column of the rotation.
        return math.atan2(xmat[3], xmat[0])

    def robot_velocity(self) -> np.ndarray:
        """(vx, vy, yaw rate): world-frame planar velocity (m/s) and yaw rate (rad/s)."""
        start = self._index.qvel
        return self.data.qvel[[start, start + 1, start + 5]].copy()

    def robot_up(self) -> np.ndarray:
        """The robot's body z axis in the world frame; (0, 0, 1) when upright."""
        return self.data.xmat[self._index.body].reshape(3, 3)[:, 2].copy()

    def set_wheel_speeds(self, left: float, right: float) -> None:
        """Velocity-servo targets of the two wheels (rad/s)."""
        self.data.ctrl[self._index.motors] = (left, right)

    def place_robot(self, heading: float, linear_speed: float) -> None:
        """Put the robot at the origin, facing ``heading``, already at speed.

        Starting at the cruise speed (wheels rolling without slip) means the
        trajectory matches the unicycle model from the first step.
        """
        index = self._index
        qpos = [0.0, 0.0, WHEEL_RADIUS, math.cos(heading / 2), 0.0, 0.0, math.sin(heading / 2)]
        self.data.qpos[index.qpos : index.qpos + 7] = qpos
        qvel = [linear_speed * math.cos(heading), linear_speed * math.sin(heading), 0, 0, 0, 0]
        self.data.qvel[index.qvel : index.qvel + 6] = qvel
        wheel_speed = linear_speed / WHEEL_RADIUS
        self.data.qvel[index.wheel_qvel] = wheel_speed
        self.set_wheel_speeds(wheel_speed, wheel_speed)


@dataclasses.dataclass(frozen=True)
class _RobotIndex:
    """Addresses of the robot's body, joints and actuators in the MuJoCo arrays."""

    body: int
    qpos: int
    qvel: int
    wheel_qvel: list[int]
    motors: list[int]


def wheel_speeds(linear_speed: float, omega: float) -> tuple[float, float]:
    """Differential drive: (left, right) wheel angular speeds for (v, omega)."""
    half_track = WHEEL_SEPARATION / 2
    left = (linear_speed - omega * half_track) / WHEEL_RADIUS
    right = (linear_speed + omega * half_track) / WHEEL_RADIUS
    return left, right


class CircleTask(base.Task):
    """Drive at constant speed; the action is the angular velocity omega."""

    def __init__(
        self,
        linear_speed: float = DEFAULT_LINEAR_SPEED,
        radius: float = DEFAULT_RADIUS,
        arena_half_width: float = DEFAULT_ARENA_HALF_WIDTH,
        omega_range: tuple[float, float] = DEFAULT_OMEGA_RANGE,
        random_heading: bool = False,
        reward: CircleReward | None = None,
        random: int | np.random.RandomState | None = None,
    ) -> None:
        self.linear_speed = float(linear_speed)
        self.radius = float(radius)
        self.arena_half_width = float(arena_half_width)
        self.omega_range = (float(omega_range[0]), float(omega_range[1]))
        self.random_heading = random_heading
        self.reward = reward if reward is not None else default_reward(radius)
        super().__init__(random=random)

    def action_spec(self, physics: Physics) -> specs.BoundedArray:
        """One continuous action: omega in ``omega_range`` (rad/s)."""
        low, high = self.omega_range
        return specs.BoundedArray(
            shape=(1,), dtype=np.float64, minimum=low, maximum=high, name="omega"
        )

    def initialize_episode(self, physics: Physics) -> None:
        heading = self.random.uniform(-math.pi, math.pi) if self.random_heading else 0.0
        physics.place_robot(heading, self.linear_speed)
        super().initialize_episode(physics)

    def before_step(self, action, physics: Physics) -> None:
        low, high = self.omega_range
        omega = float(np.clip(np.asarray(action).reshape(-1)[0], low, high))
        physics.set_wheel_speeds(*wheel_speeds(self.linear_speed, omega))

    def get_observation(self, physics: Physics) -> collections.OrderedDict:
        heading = physics.robot_heading()
        obs = collections.OrderedDict()
        obs["position"] = physics.robot_position()
        obs["heading"] = np.array([math.cos(heading), math.sin(heading)])
        obs["velocity"] = physics.robot_velocity()
        return obs

    def get_reward(self, physics: Physics) -> float:
        return float(self.reward(physics.robot_position()))

    def get_termination(self, physics: Physics) -> float | None:
        """0.0 (terminal, discount 0) once the robot is outside the workspace."""
        if np.any(np.abs(physics.robot_position()) > self.arena_half_width):
            return 0.0
        return None
