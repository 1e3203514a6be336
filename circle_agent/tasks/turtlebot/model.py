"""The TurtleBot's MuJoCo model (``turtlebot.xml``) and its :class:`Physics`.

The same model can hold ``num_robots`` independent copies of the robot
(:func:`model_xml`): they share the floor but never touch each other.
:class:`Physics` reads the robots' planar states out by name, the
dm_control suite's way (``dm_control/suite/point_mass.py``).
"""

from __future__ import annotations

import copy
import dataclasses
import functools
import math
import pathlib
import xml.etree.ElementTree as ET

import numpy as np
from dm_control import mujoco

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


def robot_name(name: str, index: int, num_robots: int) -> str:
    """Name of element ``name`` of robot ``index``: unchanged in the one-robot model."""
    return name if num_robots == 1 else f"{name}_{index}"


def _replicate_robot(root: ET.Element, num_robots: int) -> None:
    """Copy the model's robot (body and motors) ``num_robots`` times, in place.

    Copies get the suffix ``_i`` on every name and joint reference. Their
    collision geoms get ``contype=2, conaffinity=1``: each collides with the
    floor (contype 1) but no two robots collide with each other.
    """
    worldbody, actuator = root.find("worldbody"), root.find("actuator")
    robot = worldbody.find("body[@name='robot']")
    motors = list(actuator)
    worldbody.remove(robot)
    for motor in motors:
        actuator.remove(motor)
    for index in range(num_robots):
        clone = copy.deepcopy(robot)
        for element in clone.iter():
            if "name" in element.attrib:
                element.set("name", robot_name(element.get("name"), index, num_robots))
            if element.tag == "geom" and element.get("class") != "visual":
                element.set("contype", "2")
                element.set("conaffinity", "1")
        worldbody.append(clone)
        for motor in motors:
            clone = copy.deepcopy(motor)
            for key in ("name", "joint"):
                clone.set(key, robot_name(clone.get(key), index, num_robots))
            actuator.append(clone)


def _numbers(*values: float) -> str:
    # Every digit of a float64, as dm_control's mjcf writer kept them.
    return " ".join(f"{value:.17g}" for value in values)


def model_xml(radius: float = DEFAULT_RADIUS, num_robots: int = 1) -> str:
    """The MJCF model with ``num_robots`` robots and the target circle of ``radius``.

    The circle is ``_RING_SEGMENTS`` visual capsules (``target_ring_i``) added to the
    world body. The model is edited as XML with the standard library, not through
    dm_control's ``mjcf`` object model, which is about ten times slower to build and
    write the 32-robot model (BENCHMARKS.md) and whose name scoping and assets nothing
    here needs.
    """
    root = ET.fromstring(_XML_PATH.read_text())
    if num_robots > 1:
        _replicate_robot(root, num_robots)
    worldbody = root.find("worldbody")
    half_length = math.pi * radius / _RING_SEGMENTS
    for index in range(_RING_SEGMENTS):
        angle = 2 * math.pi * (index + 0.5) / _RING_SEGMENTS
        ET.SubElement(worldbody, "geom", {
            "name": f"target_ring_{index}",
            "class": "visual",
            "type": "capsule",
            "material": "target",
            "size": _numbers(0.03, half_length),
            "pos": _numbers(radius * math.cos(angle), radius * math.sin(angle), 0.003),
            # Capsules lie along their local z: point it along the circle.
            "zaxis": _numbers(-math.sin(angle), math.cos(angle), 0.0),
        })
    return ET.tostring(root, encoding="unicode")


def make_physics(
    radius: float = DEFAULT_RADIUS,
    num_robots: int = 1,
    physics_timestep: float = DEFAULT_PHYSICS_TIMESTEP,
) -> Physics:
    """Compile the model into a :class:`Physics` with the given integration step."""
    physics = Physics.from_xml_string(model_xml(radius, num_robots))
    physics.model.opt.timestep = physics_timestep
    return physics


class Physics(mujoco.Physics):
    """Physics with named read-outs of the robots' planar states.

    The plural methods return one row per robot; the singular ones read robot
    0, the only robot of the one-robot model. Indices are looked up once
    (``_index``): dm_control's named indexing is slow next to the physics
    step itself (see BENCHMARKS.md).
    """

    @functools.cached_property
    def _index(self) -> _RobotIndex:
        model = self.model
        bodies = {model.id2name(i, "body") for i in range(model.nbody)}
        num_robots = 1 if "robot" in bodies else sum(1 for b in bodies if b.startswith("robot_"))

        def ids(name: str, kind: str) -> np.ndarray:
            return np.array(
                [model.name2id(robot_name(name, i, num_robots), kind) for i in range(num_robots)]
            )

        roots = ids("root", "joint")
        wheels = [ids(name, "joint") for name in ("left_wheel", "right_wheel")]
        qvel = model.jnt_dofadr[roots]
        return _RobotIndex(
            body=ids("robot", "body"),
            qpos=model.jnt_qposadr[roots][:, None] + np.arange(7),
            qvel=qvel[:, None] + np.arange(6),
            planar_qvel=qvel[:, None] + np.array([0, 1, 5]),
            wheel_qvel=np.stack([model.jnt_dofadr[w] for w in wheels], axis=1),
            motors=np.stack(
                [ids("left_motor", "actuator"), ids("right_motor", "actuator")], axis=1
            ),
        )

    @property
    def num_robots(self) -> int:
        return len(self._index.body)

    def robot_positions(self) -> np.ndarray:
        """(x, y) of each robot's wheel-axle midpoint in the world frame (m), ``[N, 2]``."""
        return self.data.xpos[self._index.body, :2]

    def robot_headings(self) -> np.ndarray:
        """Yaw of each robot (rad, in (-pi, pi]), 0 when facing +x, ``[N]``."""
        xmat = self.data.xmat[self._index.body]
        # A body's x axis in world coordinates is the first column of its rotation.
        return np.arctan2(xmat[:, 3], xmat[:, 0])

    def robot_velocities(self) -> np.ndarray:
        """(vx, vy, yaw rate) of each robot, world frame (m/s, rad/s), ``[N, 3]``."""
        return self.data.qvel[self._index.planar_qvel]

    def robot_ups(self) -> np.ndarray:
        """Each robot's body z axis in the world frame, ``[N, 3]``; (0, 0, 1) when upright."""
        return self.data.xmat[self._index.body][:, [2, 5, 8]]

    def robot_position(self) -> np.ndarray:
        """(x, y) of robot 0's wheel-axle midpoint in the world frame (m)."""
        return self.robot_positions()[0]

    def robot_heading(self) -> float:
        """Yaw of robot 0 (rad, in (-pi, pi]), 0 when facing +x."""
        return float(self.robot_headings()[0])

    def robot_velocity(self) -> np.ndarray:
        """(vx, vy, yaw rate) of robot 0: world-frame velocity (m/s) and yaw rate (rad/s)."""
        return self.robot_velocities()[0]

    def robot_up(self) -> np.ndarray:
        """Robot 0's body z axis in the world frame; (0, 0, 1) when upright."""
        return self.robot_ups()[0]

    def set_wheel_speeds(self, left: np.ndarray | float, right: np.ndarray | float) -> None:
        """Velocity-servo targets of the wheels (rad/s), one value (or row) per robot."""
        motors = self._index.motors
        self.data.ctrl[motors[:, 0]] = left
        self.data.ctrl[motors[:, 1]] = right

    def place_target_ring(self, radius: float, center: tuple[float, float] = (0.0, 0.0)) -> None:
        """Move the drawn target circle (the ``target_ring_*`` capsules of
        :func:`model_xml`) to the circle of ``radius`` about ``center``: a picture of
        another commanded circle. Visual geoms only; the dynamics do not change."""
        model = self.model
        for index in range(_RING_SEGMENTS):
            geom = model.name2id(f"target_ring_{index}", "geom")
            angle = 2 * math.pi * (index + 0.5) / _RING_SEGMENTS
            model.geom_pos[geom, :2] = [
                center[0] + radius * math.cos(angle),
                center[1] + radius * math.sin(angle),
            ]
            model.geom_size[geom, 1] = math.pi * radius / _RING_SEGMENTS

    def place_robots(
        self,
        robots: np.ndarray,
        positions: np.ndarray,
        headings: np.ndarray,
        linear_speed: float,
    ) -> None:
        """Put ``robots`` (indices) at ``positions`` ``[n, 2]``, facing ``headings``, at speed.

        Starting at the cruise speed (wheels rolling without slip) means the
        trajectory matches the unicycle model from the first step. Call
        ``forward()`` afterwards when not inside ``reset_context()``.
        """
        index = self._index
        headings = np.asarray(headings, dtype=np.float64)
        zeros = np.zeros_like(headings)
        x, y = np.asarray(positions, dtype=np.float64).reshape(-1, 2).T
        self.data.qpos[index.qpos[robots]] = np.stack(
            [
                x,
                y,
                zeros + WHEEL_RADIUS,
                np.cos(headings / 2),
                zeros,
                zeros,
                np.sin(headings / 2),
            ],
            axis=-1,
        )
        speed = np.stack(
            [linear_speed * np.cos(headings), linear_speed * np.sin(headings)], axis=-1
        )
        self.data.qvel[index.qvel[robots]] = np.concatenate(
            [speed, np.zeros((len(headings), 4))], axis=-1
        )
        wheel_speed = linear_speed / WHEEL_RADIUS
        self.data.qvel[index.wheel_qvel[robots]] = wheel_speed
        self.data.ctrl[index.motors[robots]] = wheel_speed


@dataclasses.dataclass(frozen=True)
class _RobotIndex:
    """Addresses in the MuJoCo arrays, one row per robot."""

    body: np.ndarray
    qpos: np.ndarray
    qvel: np.ndarray
    planar_qvel: np.ndarray
    wheel_qvel: np.ndarray
    motors: np.ndarray


def wheel_speeds(linear_speed: float, omega):
    """Differential drive: (left, right) wheel angular speeds for (v, omega).

    ``omega`` may be a float or an array (one per robot).
    """
    half_track = WHEEL_SEPARATION / 2
    left = (linear_speed - omega * half_track) / WHEEL_RADIUS
    right = (linear_speed + omega * half_track) / WHEEL_RADIUS
    return left, right
