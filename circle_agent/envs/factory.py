"""``make_env(cfg)``: the dm_control task as a TorchRL environment for DQN."""

from __future__ import annotations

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
from circle_agent.envs.transforms import (
    CircleRewardTransform,
    DiscreteOmegaAction,
    policy_observation,
)
from circle_agent.rewards import CircleReward, InverseErrorReward


def make_reward(cfg: DictConfig) -> CircleReward:
    """The configured reward variant (``cfg.reward``) for the circle ``cfg.env.radius``."""
    reward = cfg.reward
    if reward.kind == "inverse":
        return InverseErrorReward(radius=cfg.env.radius, cap=reward.cap, floor=reward.floor)
    raise ValueError(f"reward.kind: unknown reward {reward.kind!r}")


def make_env(
    cfg: DictConfig,
    *,
    max_steps: int | None = None,
    random_heading: bool | None = None,
    seed: int | None = None,
) -> TransformedEnv:
    """The TurtleBot task wrapped for TorchRL, from a config composed from ``conf/``.

    Keyword arguments override ``cfg.env.max_steps`` and
    ``cfg.env.random_heading`` (evaluation uses its own rollout length and
    starts facing +x). Transforms, innermost first:

    1. ``DiscreteOmegaAction``: ``Categorical(n_actions)`` -> omega grid;
    2. ``DoubleToFloat``: dm_control's float64 observations -> float32;
    3. ``CircleRewardTransform``: the configured reward variant;
    4. ``ObservationNorm`` + ``CatTensors``: the policy ``observation``;
    5. ``StepCounter(max_steps)``: truncates episodes, counts ``step_count``;
    6. ``RewardSum``: ``episode_reward``; 7. ``InitTracker``: ``is_init``.
    """
    env_cfg = cfg.env
    reward = make_reward(cfg)
    dm_env = turtlebot.load(
        linear_speed=env_cfg.linear_speed,
        radius=env_cfg.radius,
        arena_half_width=env_cfg.arena_half_width,
        omega_range=(env_cfg.omega_min, env_cfg.omega_max),
        control_timestep=env_cfg.control_timestep,
        physics_timestep=env_cfg.physics_timestep,
        # StepCounter truncates on the TorchRL side; one mechanism only.
        max_steps=None,
        random_heading=env_cfg.random_heading if random_heading is None else random_heading,
        reward=reward,
    )
    env = TransformedEnv(
        DMControlWrapper(dm_env),
        DiscreteOmegaAction(env_cfg.omega_min, env_cfg.omega_max, env_cfg.n_actions),
    )
    env.append_transform(DoubleToFloat())
    env.append_transform(CircleRewardTransform(reward))
    env.append_transform(policy_observation(env_cfg.obs.name, env_cfg.arena_half_width))
    env.append_transform(StepCounter(max_steps or env_cfg.max_steps))
    env.append_transform(RewardSum())
    env.append_transform(InitTracker())
    if seed is not None:
        env.set_seed(seed)
    return env
