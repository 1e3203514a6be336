"""``MultiRobotEnv``: N independent robots in one MuJoCo model, as a batched TorchRL env.

torchrl's ``DMControlWrapper`` steps one dm_control ``Environment``, whose
episodes start and end for the whole model at once, and pays its Python
overhead once per frame. This environment drives :class:`~.robots.Robots`:
batch size ``[N]``, one physics step advances every robot, and each robot is
reset on its own (TorchRL's ``_reset`` mask) when it leaves the arena or its
episode is truncated. Specs and keys match what ``DMControlWrapper`` gives for
the single-robot task, so the transforms of ``make_env`` apply unchanged; two of them,
:class:`PolicyObservationTransform` and :class:`FinishObservation`, are here.
With ``randomize`` (``env.randomize``) the robots' commands, speeds and sensed poses
are perturbed per robot and episode (``perturbations.Randomization``).
"""

from __future__ import annotations

import numpy as np
import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.data import Bounded, Categorical, Composite, Unbounded
from torchrl.envs import EnvBase, Transform

from circle_agent.tasks.turtlebot.goals import GOAL_KEY, GOAL_SIZE
from circle_agent.tasks.turtlebot.observation import POLICY_OBSERVATION_KEY, PolicyObservation
from circle_agent.tasks.turtlebot.perturbations import Randomization
from circle_agent.tasks.turtlebot.robots import Robots

_OBSERVATION_SIZES = {"position": 2, "heading": 2, "velocity": 3, GOAL_KEY: GOAL_SIZE}


class MultiRobotEnv(EnvBase):
    """``num_robots`` TurtleBots driving at once; batch size ``[num_robots]``.

    Keys per robot: ``position`` (2), ``heading`` (2), ``velocity`` (3), ``goal``
    (3: the commanded circle, drawn with each robot's episode) and ``reward``,
    in ``dtype``: float64 as dm_control gives them, or float32, the dtype the
    policy and the replay buffer use, so that no ``DoubleToFloat`` is needed.
    The reward is the task's reward of the float32 state the step returns,
    about the robot's goal, computed once. ``action`` is omega,
    ``Bounded`` of shape ``(1,)`` in float64. ``terminated`` marks a robot that
    left the workspace; this env never truncates (``StepCounter`` does).
    Keyword arguments are those of :class:`~.robots.Robots` (``seed`` for its
    ``random``).
    """

    def __init__(
        self,
        num_robots: int,
        seed: int | None = None,
        dtype: torch.dtype = torch.float64,
        randomize: dict[str, float] | None = None,
        **robot_kwargs,
    ) -> None:
        super().__init__(batch_size=torch.Size([num_robots]), device="cpu")
        self.robots = Robots(num_robots, random=seed, **robot_kwargs)
        self.float_dtype = dtype
        self.randomization: Randomization | None = None
        """``env.randomize`` (``randomize``: its strengths by name): the commands and the
        sensed position and heading perturbed per robot and episode; the reward pays the
        true state."""
        if randomize:
            self.randomization = Randomization(randomize, num_robots, seed)
            self.robots.task.speed_scale = self.randomization.speed
        self._make_specs(num_robots, self.robots.task.omega_range)

    @property
    def physics(self):
        return self.robots.physics

    @property
    def task(self):
        return self.robots.task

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

    def _observation(self, obs: dict | None = None) -> TensorDict:
        obs = self.robots.observation() if obs is None else obs
        if self.randomization is not None:
            position, heading = self.randomization.sensed(obs["position"], obs["heading"])
            obs = dict(obs, position=position, heading=heading)
        return TensorDict(
            {key: torch.from_numpy(value).to(self.float_dtype) for key, value in obs.items()},
            batch_size=self.batch_size,
            device=self.device,
        )

    def _reset(self, tensordict: TensorDictBase | None = None, **kwargs) -> TensorDictBase:
        mask = None if tensordict is None else tensordict.get("_reset", None)
        robots = None if mask is None or bool(mask.all()) else mask.reshape(-1).numpy()
        self.robots.reset(robots)
        if self.randomization is not None:
            self.randomization.reset(None if robots is None else np.flatnonzero(robots))
        out = self._observation()
        false = torch.zeros((*self.batch_size, 1), dtype=torch.bool)
        out.update({"done": false, "terminated": false.clone(), "truncated": false.clone()})
        return out

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        omega = tensordict.get("action").numpy()
        if self.randomization is not None:
            omega = self.randomization.commanded(omega)
        self.robots.step(omega)
        obs = self.robots.observation()
        # The reward of the state just read out, rather than reading the physics again.
        reward = self.robots.reward_of(obs["position"], obs["velocity"], obs[GOAL_KEY])
        out = self._observation(obs)
        reward = torch.from_numpy(reward).to(self.float_dtype)
        terminated = torch.from_numpy(self.robots.outside()).unsqueeze(-1)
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
        self.robots.seed(seed)
        if self.randomization is not None:
            self.randomization.seed(seed)


class PolicyObservationTransform(Transform):
    """Writes one frame of ``observation`` from the env's signals and ``goal`` with
    :class:`PolicyObservation` (``CatFrames`` after it stacks the history).

    torchrl's ``ObservationNorm`` + ``CatTensors`` compute the same numbers,
    but as a second definition of the observation beside the one that the
    greedy rollout, the policy maps and the Gymnasium face use.
    """

    def __init__(self, observation: PolicyObservation) -> None:
        super().__init__(
            in_keys=[*observation.signals, GOAL_KEY], out_keys=[POLICY_OBSERVATION_KEY]
        )
        self.observation = observation

    def _call(self, next_tensordict: TensorDictBase) -> TensorDictBase:
        state = {key: next_tensordict.get(key) for key in self.in_keys}
        next_tensordict.set(self.out_keys[0], self.observation(state))
        return next_tensordict

    def _reset(self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase):
        return self._call(tensordict_reset)

    def transform_observation_spec(self, observation_spec: Composite) -> Composite:
        observation_spec[self.out_keys[0]] = Unbounded(
            (*observation_spec.shape, self.observation.frame_size),
            dtype=torch.float32,
            device=observation_spec.device,
        )
        return observation_spec

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.observation})"


class FinishObservation(Transform):
    """``observation`` after ``CatFrames`` made into the policy's observation by
    :meth:`PolicyObservation.finish` (a mode with a finish); the shape stays."""

    def __init__(self, observation: PolicyObservation) -> None:
        super().__init__(in_keys=[POLICY_OBSERVATION_KEY], out_keys=[POLICY_OBSERVATION_KEY])
        self.observation = observation

    def _call(self, next_tensordict: TensorDictBase) -> TensorDictBase:
        key = self.in_keys[0]
        next_tensordict.set(key, self.observation.finish(next_tensordict.get(key)))
        return next_tensordict

    def _reset(self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase):
        return self._call(tensordict_reset)
