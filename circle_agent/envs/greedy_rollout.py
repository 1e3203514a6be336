"""Greedy evaluation rollouts of the TurtleBot, stepped on the MuJoCo physics directly.

A greedy evaluation is one long sequential rollout of one robot. Through
TorchRL (``make_env(evaluation=True).rollout(policy)``) each step costs about
1.1 ms here in transforms and tensordict bookkeeping against 0.08 ms of
physics, and the 2000-step evaluations took about 45 % of a default run's
wall clock. :class:`GreedyRollout` drives the same physics and task as
:class:`~circle_agent.envs.multi_robot.MultiRobotEnv` with one robot, builds
the same policy observation as the ``policy_observation`` transforms and
calls the Q network's MLP on a plain tensor. ``tests/test_greedy_rollout.py``
checks that it drives exactly the trajectory of the TorchRL rollout.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
from omegaconf import DictConfig
from torch import nn
from torchrl.modules import QValueActor

from circle_agent.envs.factory import task_kwargs
from circle_agent.envs.multi_robot import MultiRobotEnv
from circle_agent.envs.transforms import OBSERVATION_KEYS, omega_grid


@dataclass(frozen=True)
class RolloutPath:
    """One greedy rollout: ``T`` actions, ``T + 1`` states."""

    positions: np.ndarray
    """``[T + 1, 2]`` robot positions, the start included (float64)."""
    headings: np.ndarray
    """``[T + 1, 2]`` (cos, sin) of the heading."""
    rewards: torch.Tensor
    """``[T]`` rewards of the configured variant (float32, as the TorchRL env gives)."""
    left_arena: bool
    """Whether the rollout ended by leaving the workspace."""


def q_value_mlp(q_network: QValueActor | nn.Module) -> nn.Module:
    """The ``observation -> Q values`` module inside a ``QValueActor``."""
    if isinstance(q_network, QValueActor):
        return q_network.module[0].module
    return q_network


class GreedyRollout:
    """Greedy rollouts of one robot from the evaluation start state (origin, facing +x)."""

    def __init__(self, cfg: DictConfig) -> None:
        env_cfg = cfg.env
        kwargs = task_kwargs(cfg, evaluation=True)
        self._reward_fn = kwargs["reward"]
        self._env = MultiRobotEnv(1, **kwargs)
        self._grid = omega_grid(env_cfg.omega_min, env_cfg.omega_max, env_cfg.n_actions).numpy()
        # As ObservationNorm(loc=0, scale=1/position_scale) computes it, in float32.
        self._scale = np.float32(1.0 / env_cfg.position_scale)
        self._with_heading = "heading" in OBSERVATION_KEYS[env_cfg.obs.name]

    def _observation(self, position: np.ndarray, heading: np.ndarray) -> torch.Tensor:
        scaled = position.astype(np.float32) * self._scale
        if self._with_heading:
            scaled = np.concatenate([scaled, heading.astype(np.float32)])
        return torch.from_numpy(scaled)

    def __call__(self, q_network: QValueActor | nn.Module, steps: int) -> RolloutPath:
        """Drive ``steps`` greedy steps (fewer if the robot leaves the workspace)."""
        physics, task, mlp = self._env.physics, self._env.task, q_value_mlp(q_network)
        with physics.reset_context():
            task.initialize_episode(physics)
        positions = np.empty((steps + 1, 2))
        headings = np.empty((steps + 1, 2))
        velocities = np.empty((steps, 3))
        angle = physics.robot_headings()[0]
        positions[0], headings[0] = physics.robot_positions()[0], (np.cos(angle), np.sin(angle))
        length, left_arena = steps, False
        with torch.inference_mode():
            for t in range(steps):
                action = int(mlp(self._observation(positions[t], headings[t])).argmax())
                task.before_step(self._grid[action], physics)
                physics.step(self._env.n_sub_steps)
                task.after_step(physics)
                angle = physics.robot_headings()[0]
                positions[t + 1] = physics.robot_positions()[0]
                headings[t + 1] = (np.cos(angle), np.sin(angle))
                velocities[t] = physics.robot_velocities()[0]
                if task.outside(physics)[0]:
                    length, left_arena = t + 1, True
                    break
        rewards = self._reward_fn(
            torch.from_numpy(positions[1 : length + 1]).float(),
            torch.from_numpy(velocities[:length]).float(),
        )
        return RolloutPath(positions[: length + 1], headings[: length + 1], rewards, left_arena)

    def close(self) -> None:
        self._env.close()
