"""``make_env(cfg)``: the configured task (``env=turtlebot`` or a maze) as a TorchRL env."""

from __future__ import annotations

from typing import Any

import torch
from omegaconf import DictConfig
from torchrl.envs import (
    DMControlWrapper,
    DoubleToFloat,
    InitTracker,
    RewardSum,
    StepCounter,
    TransformedEnv,
)

from circle_agent.envs import turtlebot
from circle_agent.envs.multi_robot import MultiRobotEnv
from circle_agent.envs.transforms import (
    OBSERVATION_KEYS,
    CircleRewardTransform,
    DiscreteOmegaAction,
    EpisodeCounter,
    policy_observation,
)
from circle_agent.maze.env import MazeEnv
from circle_agent.maze.layouts import MazeLayout, make_layout
from circle_agent.rewards import (
    CircleReward,
    InverseErrorReward,
    SparseBandReward,
    TangentialReward,
)


def make_reward(cfg: DictConfig) -> CircleReward:
    """The configured reward variant (``cfg.reward``) for the circle ``cfg.env.radius``."""
    reward = cfg.reward
    if reward.kind == "inverse":
        return InverseErrorReward(radius=cfg.env.radius, cap=reward.cap, floor=reward.floor)
    if reward.kind == "tangential":
        return TangentialReward(radius=cfg.env.radius, cap=reward.cap, floor=reward.floor)
    if reward.kind == "sparse_band":
        return SparseBandReward(radius=cfg.env.radius, band=reward.band)
    raise ValueError(f"reward.kind: unknown reward {reward.kind!r}")


_OBSERVATION_SIZES = {"position": 2, "heading": 2}


def maze_layout(env_cfg: DictConfig) -> MazeLayout:
    """The layout of an ``env=maze1d`` / ``env=maze2d`` config."""
    return make_layout(env_cfg.layout, env_cfg.targets)


def observation_size(env_cfg: DictConfig) -> int:
    """Length of the policy ``observation`` vector."""
    if env_cfg.name == "maze":
        return maze_layout(env_cfg).n_states
    return sum(_OBSERVATION_SIZES[key] for key in OBSERVATION_KEYS[env_cfg.obs.name])


def num_actions(env_cfg: DictConfig) -> int:
    """Number of discrete actions the policy chooses from."""
    if env_cfg.name == "maze":
        return len(maze_layout(env_cfg).actions)
    return env_cfg.n_actions


def make_maze_env(cfg: DictConfig, *, evaluation: bool = False, seed: int | None = None):
    """A maze (``env=maze1d`` or ``env=maze2d``): ``env.num_robots`` walkers at once.

    Evaluation walks one walker from the start, ``eval.steps`` at most.
    """
    env_cfg = cfg.env
    base = MazeEnv(
        maze_layout(env_cfg),
        batch_size=1 if evaluation else env_cfg.num_robots,
        random_start=env_cfg.random_start and not evaluation,
    )
    env = TransformedEnv(base, StepCounter(cfg.eval.steps if evaluation else env_cfg.max_steps))
    env.append_transform(RewardSum())
    env.append_transform(InitTracker())
    env.append_transform(EpisodeCounter())
    if seed is not None:
        env.set_seed(seed)
    return env


def task_kwargs(cfg: DictConfig, *, evaluation: bool = False) -> dict[str, Any]:
    """Keyword arguments of the TurtleBot task (:func:`turtlebot.load`,
    :class:`MultiRobotEnv`) for the training or the evaluation episodes.

    Evaluation episodes start at the origin facing +x.
    """
    env_cfg = cfg.env
    return dict(
        linear_speed=env_cfg.linear_speed,
        radius=env_cfg.radius,
        arena_half_width=env_cfg.arena_half_width,
        omega_range=(env_cfg.omega_min, env_cfg.omega_max),
        control_timestep=env_cfg.control_timestep,
        physics_timestep=env_cfg.physics_timestep,
        random_heading=env_cfg.random_heading and not evaluation,
        start_radius=0.0 if evaluation else env_cfg.start_radius,
        reward=make_reward(cfg),
    )


def make_env(
    cfg: DictConfig,
    *,
    evaluation: bool = False,
    max_steps: int | None = None,
    seed: int | None = None,
) -> TransformedEnv:
    """The TurtleBot task wrapped for TorchRL, from a config composed from ``conf/``.

    With ``env.num_robots == 1`` the base env is torchrl's ``DMControlWrapper``
    around :func:`turtlebot.load`; with more, it is :class:`MultiRobotEnv`
    (batch size ``[num_robots]``, robots reset independently).
    ``evaluation=True`` gives the evaluation env instead: one robot, starting
    at the origin facing +x, ``eval.steps`` long. ``max_steps`` overrides the
    episode length. Transforms, innermost first:

    1. ``DiscreteOmegaAction``: ``Categorical(n_actions)`` -> omega grid;
    2. one robot only: ``DoubleToFloat`` (dm_control's float64 observations
       -> float32) and ``CircleRewardTransform`` (the configured reward of the
       float32 state); ``MultiRobotEnv`` gives both itself;
    3. ``ObservationNorm`` + ``CatTensors``: the policy ``observation``;
    4. ``StepCounter(max_steps)``: truncates episodes, counts ``step_count``;
    5. ``RewardSum``: ``episode_reward``; 6. ``InitTracker``: ``is_init``;
    7. ``EpisodeCounter``: each environment's ``episode`` index.
    """
    if cfg.env.name == "maze":
        return make_maze_env(cfg, evaluation=evaluation, seed=seed)
    env_cfg = cfg.env
    kwargs = task_kwargs(cfg, evaluation=evaluation)
    num_robots = 1 if evaluation else env_cfg.num_robots
    if max_steps is None:
        max_steps = cfg.eval.steps if evaluation else env_cfg.max_steps
    action = DiscreteOmegaAction(env_cfg.omega_min, env_cfg.omega_max, env_cfg.n_actions)
    if num_robots == 1:
        # StepCounter truncates on the TorchRL side; one mechanism only.
        env = TransformedEnv(DMControlWrapper(turtlebot.load(max_steps=None, **kwargs)), action)
        env.append_transform(DoubleToFloat())
        env.append_transform(CircleRewardTransform(kwargs["reward"]))
    else:
        # float32 and the reward of the float32 state from the env itself:
        # the same values as the two transforms above, without their cost.
        env = TransformedEnv(MultiRobotEnv(num_robots, dtype=torch.float32, **kwargs), action)
    env.append_transform(policy_observation(env_cfg.obs.name, env_cfg.position_scale))
    env.append_transform(StepCounter(max_steps))
    env.append_transform(RewardSum())
    env.append_transform(InitTracker())
    env.append_transform(EpisodeCounter())
    if seed is not None:
        # Before anyone's first reset (a collector resets at construction).
        env.set_seed(seed)
    return env
