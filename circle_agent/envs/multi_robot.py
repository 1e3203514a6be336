"""``MultiRobotEnv``: N independent robots in one MuJoCo model, as a batched TorchRL env.

torchrl's ``DMControlWrapper`` steps one dm_control ``Environment``, whose
episodes start and end for the whole model at once, and pays its Python
overhead once per frame. This environment drives :class:`MultiRobotCircleTask`
directly: batch size ``[N]``, one physics step advances every robot, and each
robot is reset on its own (TorchRL's ``_reset`` mask) when it leaves the arena
or its episode is truncated. Specs and keys match what ``DMControlWrapper``
gives for the single-robot task, so the transforms of ``make_env`` apply
unchanged.
"""

from __future__ import annotations

import numpy as np
import torch
from dm_control.rl import control
from tensordict import TensorDict, TensorDictBase
from torchrl.data import Bounded, Categorical, Composite, Unbounded
from torchrl.envs import EnvBase

from circle_agent.envs.turtlebot import (
    DEFAULT_ARENA_HALF_WIDTH,
    DEFAULT_CONTROL_TIMESTEP,
    DEFAULT_LINEAR_SPEED,
    DEFAULT_OMEGA_RANGE,
    DEFAULT_PHYSICS_TIMESTEP,
    DEFAULT_RADIUS,
    MultiRobotCircleTask,
    make_physics,
)
from circle_agent.rewards import CircleReward

_OBSERVATION_SIZES = {"position": 2, "heading": 2, "velocity": 3}


class MultiRobotEnv(EnvBase):
    """``num_robots`` TurtleBots driving at once; batch size ``[num_robots]``.

    Keys per robot: ``position`` (2), ``heading`` (2), ``velocity`` (3), and
    ``reward``, in ``dtype``: float64 as dm_control gives them, or float32,
    the dtype the policy and the replay buffer use, so that no
    ``DoubleToFloat`` is needed. The reward is the task's reward of the
    position and velocity the step returns, computed once, in that dtype.
    ``action`` is omega, ``Bounded`` of shape ``(1,)`` in float64.
    ``terminated`` marks a robot that left the workspace; this env never
    truncates (``StepCounter`` does).
    """

    def __init__(
        self,
        num_robots: int,
        linear_speed: float = DEFAULT_LINEAR_SPEED,
        radius: float = DEFAULT_RADIUS,
        arena_half_width: float = DEFAULT_ARENA_HALF_WIDTH,
        omega_range: tuple[float, float] = DEFAULT_OMEGA_RANGE,
        control_timestep: float = DEFAULT_CONTROL_TIMESTEP,
        physics_timestep: float = DEFAULT_PHYSICS_TIMESTEP,
        random_heading: bool = False,
        start_radius: float = 0.0,
        reward: CircleReward | None = None,
        seed: int | None = None,
        dtype: torch.dtype = torch.float64,
    ) -> None:
        super().__init__(batch_size=torch.Size([num_robots]), device="cpu")
        self.physics = make_physics(radius, num_robots, physics_timestep)
        # As dm_control's Environment does: step with up-to-date positions.
        self.physics.legacy_step = True
        self.task = MultiRobotCircleTask(
            num_robots=num_robots,
            linear_speed=linear_speed,
            radius=radius,
            arena_half_width=arena_half_width,
            omega_range=omega_range,
            random_heading=random_heading,
            start_radius=start_radius,
            reward=reward,
            random=seed,
        )
        self.n_sub_steps = control.compute_n_steps(control_timestep, physics_timestep)
        self.float_dtype = dtype
        self._make_specs(num_robots, omega_range)
        self._all_robots = np.arange(num_robots)

    def _make_specs(self, num_robots: int, omega_range: tuple[float, float]) -> None:
        shape, dtype = (num_robots,), self.float_dtype
        self.observation_spec = Composite(
            {
                key: Unbounded((*shape, size), dtype=dtype)
                for key, size in _OBSERVATION_SIZES.items()
            },
            shape=shape,
        )
        self.action_spec = Bounded(omega_range[0], omega_range[1], (*shape, 1), dtype=torch.float64)
        self.reward_spec = Unbounded((*shape, 1), dtype=dtype)
        self.done_spec = Composite(
            {
                key: Categorical(2, (*shape, 1), dtype=torch.bool)
                for key in ("done", "terminated", "truncated")
            },
            shape=shape,
        )

    def _observation(self) -> TensorDict:
        obs = self.task.get_observation(self.physics)
        return TensorDict(
            {key: torch.from_numpy(value).to(self.float_dtype) for key, value in obs.items()},
            batch_size=self.batch_size,
            device=self.device,
        )

    def _reset(self, tensordict: TensorDictBase | None = None, **kwargs) -> TensorDictBase:
        mask = None if tensordict is None else tensordict.get("_reset", None)
        if mask is None or bool(mask.all()):
            with self.physics.reset_context():
                self.task.initialize_episode(self.physics)
        else:
            robots = self._all_robots[mask.reshape(-1).numpy()]
            self.task.reset_robots(self.physics, robots)
            self.physics.forward()
        out = self._observation()
        false = torch.zeros((*self.batch_size, 1), dtype=torch.bool)
        out.update({"done": false, "terminated": false.clone(), "truncated": false.clone()})
        return out

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        action = tensordict.get("action").numpy()
        self.task.before_step(action, self.physics)
        self.physics.step(self.n_sub_steps)
        self.task.after_step(self.physics)
        out = self._observation()
        reward = self.task.reward(out.get("position"), out.get("velocity"))
        terminated = torch.from_numpy(self.task.outside(self.physics)).unsqueeze(-1)
        out.update(
            {
                "reward": reward.unsqueeze(-1),
                "done": terminated,
                "terminated": terminated.clone(),
                "truncated": torch.zeros_like(terminated),
            }
        )
        return out

    def _set_seed(self, seed: int | None) -> None:
        self.task._random = np.random.RandomState(seed)
