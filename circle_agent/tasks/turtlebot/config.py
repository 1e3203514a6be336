"""The ``env=turtlebot`` config: its schema and the checks a type cannot express."""

from __future__ import annotations

from dataclasses import dataclass, field, fields
from enum import Enum

from omegaconf import DictConfig

from circle_agent.common.options import require
from circle_agent.tasks.base import EnvConfig, check_episodes
from circle_agent.tasks.turtlebot.observation import OBSERVATION_MODES

Observation = Enum("Observation", {name: name for name in OBSERVATION_MODES})
"""What the Q network sees (``env.obs``): one member per mode that
``tasks/turtlebot/observation.py`` declares, named as it is."""


@dataclass
class RandomizeConfig:
    """Domain randomisation of the training robots (``perturbations.Randomization``): each
    robot draws its perturbation anew with every episode, each strength uniformly up to
    the one given here; null (the default) leaves that perturbation out. The evaluations
    drive the unperturbed task."""

    position_noise: float | None = None
    """Largest standard deviation of the noise on the sensed position (m, per axis, per step)."""
    heading_noise: float | None = None
    """Largest standard deviation of the noise on the sensed heading (rad, per step)."""
    drift: float | None = None
    """Largest growth rate of a bias on the sensed position (m per 1,000 steps; its
    direction drawn per episode)."""
    delay: int | None = None
    """Most control steps between the policy's choice and the command (constant per episode)."""
    speed_error: float | None = None
    """The robot drives at ``1 + u`` times ``env.linear_speed``, ``u`` drawn in
    ``[-speed_error, speed_error]``."""
    slip: float | None = None
    """The robot turns at ``1 + u`` times the commanded omega, ``u`` in ``[-slip, slip]``."""
    slip_noise: float | None = None
    """Largest standard deviation of per-step Gaussian noise on the omega reached (rad/s)."""

    @staticmethod
    def strengths(randomize: DictConfig | None) -> dict[str, float]:
        """The strengths that are set (non-null and non-zero), by name; empty: none."""
        if randomize is None:
            return {}
        return {f.name: randomize[f.name] for f in fields(RandomizeConfig)
                if randomize.get(f.name) not in (None, 0)}


@dataclass
class TurtleBotEnvConfig(EnvConfig):
    """The dm_control TurtleBot circle task (``tasks/turtlebot/``)."""

    name: str = "turtlebot"
    linear_speed: float = 0.3
    omega_min: float = -1.0
    omega_max: float = 1.0
    n_actions: int = 21
    radius: float = 3.0
    arena_half_width: float = 10.0
    control_timestep: float = 0.1
    physics_timestep: float = 0.01
    max_steps: int = 500
    random_heading: bool = True
    start_radius: float = 6.0
    num_robots: int = 32
    obs: Observation = Observation.xy_heading
    history: int = 4
    position_scale: float = 3.0
    randomize: RandomizeConfig = field(default_factory=RandomizeConfig)


def check_turtlebot_env(env: DictConfig) -> None:
    require(env.linear_speed > 0, "env.linear_speed", "> 0", env.linear_speed)
    require(env.n_actions >= 2, "env.n_actions", ">= 2", env.n_actions)
    require(
        env.omega_min < env.omega_max,
        "env.omega_min",
        f"< env.omega_max = {env.omega_max}",
        env.omega_min,
    )
    require(env.arena_half_width > 0, "env.arena_half_width", "> 0", env.arena_half_width)
    require(
        0 < env.radius < env.arena_half_width,
        "env.radius",
        f"> 0 and < env.arena_half_width = {env.arena_half_width}",
        env.radius,
    )
    require(env.physics_timestep > 0, "env.physics_timestep", "> 0", env.physics_timestep)
    substeps = env.control_timestep / env.physics_timestep
    require(
        substeps >= 1 - 1e-9 and abs(substeps - round(substeps)) < 1e-6,
        "env.control_timestep",
        f"a positive multiple of env.physics_timestep = {env.physics_timestep}",
        env.control_timestep,
    )
    check_episodes(env)
    require(env.history >= 1, "env.history", ">= 1", env.history)
    require(env.position_scale > 0, "env.position_scale", "> 0", env.position_scale)
    randomized = RandomizeConfig.strengths(env.randomize)
    for name, value in randomized.items():
        require(value >= 0, f"env.randomize.{name}", ">= 0 or null", value)
    if randomized:
        require(env.num_robots >= 2, "env.num_robots",
                ">= 2 with env.randomize (the batched training env draws it)", env.num_robots)
    require(
        0 <= env.start_radius < env.arena_half_width,
        "env.start_radius",
        f">= 0 and < env.arena_half_width = {env.arena_half_width}",
        env.start_radius,
    )
