"""``TurtleBotTask``: the circle task's facts, envs, evaluations and figures.

``make_env`` is where the design's shape shows: with one robot the base env
is torchrl's ``DMControlWrapper`` around the dm_control task of
:func:`~.domain.load`, adapted to DQN by transforms; with more it is the
batched :class:`~.env.MultiRobotEnv`, which gives the same keys itself.
"""

from __future__ import annotations

import copy
import functools
import sys
from pathlib import Path
from typing import Any

import numpy as np
import torch
from omegaconf import DictConfig
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase
from torchrl.envs import CatFrames, DMControlWrapper, DoubleToFloat, TransformedEnv

from circle_agent.common.options import require
from circle_agent.tasks.base import (
    OUTSIDE_PREFIX,
    ActionValues,
    Evaluator,
    GoalFunctions,
    Task,
)
from circle_agent.tasks.evaluation import Evaluation
from circle_agent.tasks.transforms import finish_env
from circle_agent.tasks.turtlebot import domain
from circle_agent.tasks.turtlebot.actions import DiscreteOmegaAction, omega_grid
from circle_agent.tasks.turtlebot.config import RandomizeConfig
from circle_agent.tasks.turtlebot.env import (
    FinishObservation,
    MultiRobotEnv,
    PolicyObservationTransform,
)
from circle_agent.tasks.turtlebot.goals import (
    GOAL_KEY,
    CircleGoals,
    held_out_goals,
    make_goals,
    turning_circle,
)
from circle_agent.tasks.turtlebot.greedy_rollout import GreedyRollout
from circle_agent.tasks.turtlebot.metrics import circle_metrics
from circle_agent.tasks.turtlebot.observation import (
    POLICY_OBSERVATION_KEY,
    PolicyObservation,
)
from circle_agent.tasks.turtlebot.oracle import READS, CircleOracle
from circle_agent.tasks.turtlebot.perturbations import SENSED, SWEEP, Perturbation
from circle_agent.tasks.turtlebot.rewards import REWARDS, CircleReward

_WARNED: set[str] = set()
"""The warnings this process has printed."""


class TurtleBotTask(Task):
    """``env=turtlebot``: drive the commanded circle (``goal``; by default radius
    ``env.radius`` round the origin)."""

    name = "turtlebot"
    renders_video = True

    def __init__(
        self,
        env_cfg: DictConfig,
        reward_cfg: DictConfig,
        eval_cfg: DictConfig,
        goal_cfg: DictConfig | None = None,
    ):
        super().__init__(env_cfg, eval_cfg)
        self.reward_cfg = reward_cfg
        self.reward: CircleReward = REWARDS.build(reward_cfg, env_cfg.radius)
        self.goals: CircleGoals = make_goals(goal_cfg, env_cfg.radius, env_cfg.arena_half_width)
        self.held_out = held_out_goals(goal_cfg, env_cfg.arena_half_width)
        self._warn_if_too_short(eval_cfg)
        conditioned = goal_cfg is not None and goal_cfg.in_observation
        obs = env_cfg.obs.name
        require(
            not (conditioned and PolicyObservation.frames_for(obs, env_cfg.history) > 1),
            "env.obs",
            "an observation of one frame with goal.in_observation=true "
            "(HER relabels one state)",
            env_cfg.obs.name,
        )
        self.observation = PolicyObservation.of(
            obs,
            env_cfg.position_scale,
            history=env_cfg.history,
            linear_speed=env_cfg.linear_speed,
            control_timestep=env_cfg.control_timestep,
            goal_conditioned=conditioned,
        )
        self.observation_size = self.observation.size
        self.position_frames = self.observation.stacked_positions
        self.n_actions = env_cfg.n_actions
        self.action_values = omega_grid(env_cfg.omega_min, env_cfg.omega_max, env_cfg.n_actions)
        self.randomized = RandomizeConfig.strengths(env_cfg.get("randomize"))
        """``env.randomize``'s strengths by name, for the training env (empty: none)."""

    def robot_kwargs(self, *, evaluation: bool = False) -> dict[str, Any]:
        """Keyword arguments of the robots (:func:`~.domain.load`, :class:`~.robots.Robots`)
        for the training or the evaluation episodes (from the origin, facing +x)."""
        env = self.env_cfg
        return dict(
            linear_speed=env.linear_speed,
            radius=env.radius,
            arena_half_width=env.arena_half_width,
            omega_range=(env.omega_min, env.omega_max),
            control_timestep=env.control_timestep,
            physics_timestep=env.physics_timestep,
            random_heading=env.random_heading and not evaluation,
            start_radius=0.0 if evaluation else env.start_radius,
            reward=self.reward,
            goals=self.goals.evaluation() if evaluation else self.goals,
        )

    def _warn_if_too_short(self, ev: DictConfig) -> None:
        """Warn when an evaluation cannot pass the circling test however well the policy
        drives: the steps after ``eval.window_start`` are fewer than
        ``eval.circling_min_laps`` laps of the largest circle it commands."""
        env = self.env_cfg
        radius = max([float(self.goals.goal[0]), *(float(c[0]) for c in self.held_out)])
        lap_steps = 2 * np.pi * radius / (env.linear_speed * env.control_timestep)
        needed = ev.window_start + int(np.ceil(ev.circling_min_laps * lap_steps))
        message = (
            f"warning: eval.steps={ev.steps} cannot show a circle: at {env.linear_speed} m/s a "
            f"lap of the {radius:g} m circle takes {lap_steps:.0f} steps, and the circling test "
            f"counts {ev.circling_min_laps:g} lap(s) after eval.window_start={ev.window_start};"
            f" use eval.steps >= {needed}"
        )
        if ev.steps < needed and message not in _WARNED:
            _WARNED.add(message)  # once per process: a run builds its task more than once
            print(message, file=sys.stderr)

    def make_env(
        self, *, evaluation: bool = False, max_steps: int | None = None, seed: int | None = None
    ) -> TransformedEnv:
        """The task wrapped for TorchRL. ``max_steps`` overrides the episode length.

        Transforms, innermost first:

        1. ``DiscreteOmegaAction``: ``Categorical(n_actions)`` -> omega grid;
        2. one robot only: ``DoubleToFloat`` (dm_control's float64 observations
           and reward -> float32; the task's reward is already a float32 value);
        3. ``PolicyObservationTransform``: the policy ``observation``, and with
           a mode of several frames torchrl's ``CatFrames`` (``xy_history``: the last
           ``env.history``), and for a mode with a finish ``FinishObservation``;
        4. ``StepCounter(max_steps)``, ``RewardSum``, ``InitTracker``,
           ``EpisodeCounter`` (``tasks/transforms.py``).
        """
        env_cfg = self.env_cfg
        kwargs = self.robot_kwargs(evaluation=evaluation)
        num_robots = 1 if evaluation else env_cfg.num_robots
        if max_steps is None:
            max_steps = self.eval_cfg.steps if evaluation else env_cfg.max_steps
        action = DiscreteOmegaAction(env_cfg.omega_min, env_cfg.omega_max, env_cfg.n_actions)
        if num_robots == 1:
            # StepCounter truncates on the TorchRL side; one mechanism only.
            env = TransformedEnv(DMControlWrapper(domain.load(max_steps=None, **kwargs)), action)
            env.append_transform(DoubleToFloat())
        else:
            randomize = None if evaluation else self.randomized
            robots = MultiRobotEnv(num_robots, dtype=torch.float32, randomize=randomize, **kwargs)
            env = TransformedEnv(robots, action)
        env.append_transform(PolicyObservationTransform(self.observation))
        if self.observation.history > 1:
            env.append_transform(
                CatFrames(self.observation.history, dim=-1, in_keys=[POLICY_OBSERVATION_KEY])
            )
        if self.observation.mode.finish is not None:
            env.append_transform(FinishObservation(self.observation))
        return finish_env(env, max_steps, seed)

    def make_evaluator(self) -> Evaluator:
        if self.eval_cfg.rollout.name == "mujoco":
            return MujocoEvaluator(self)
        return Evaluator(self)

    def evaluation_from_path(
        self,
        episode_return: float,
        positions: np.ndarray,
        headings: np.ndarray,
        goals: np.ndarray | None = None,
    ) -> Evaluation:
        """The evaluation of a driven path ``[T + 1, 2]`` (the start state first), about
        the goals ``[T + 1, 3]`` commanded at each state (default: the evaluation goal)."""
        ev = self.eval_cfg
        if goals is None:
            goals = self.goals.goal[None]
        reached = np.broadcast_to(np.asarray(goals, dtype=np.float64), (len(positions), 3))[1:]
        metrics = circle_metrics(
            positions[1:],
            radius=reached[:, 0],
            window_start=ev.window_start,
            max_radius_error=ev.circling_max_radius_error,
            min_laps=ev.circling_min_laps,
            center=reached[:, 1:],
        )
        return Evaluation(episode_return, metrics, positions, headings, goals=reached)

    def evaluation_of(self, rollout: TensorDictBase) -> Evaluation:
        def path(key: str) -> np.ndarray:
            return torch.cat([rollout[key][:1], rollout["next", key]]).numpy()

        return self.evaluation_from_path(
            float(rollout["next", "reward"].sum()),
            path("position"),
            path("heading"),
            path(GOAL_KEY),
        )

    def export_contract(self) -> dict:
        """The observation (``observation.PolicyObservation``: its frame, scale and history),
        the omega of each action index with the constant linear speed, the control period
        and the commanded circle (the evaluation's)."""
        env = self.env_cfg
        radius, cx, cy = (float(value) for value in self.goals.goal)
        return {
            "observation": self.observation.contract(),
            "actions": {
                "omega": [float(omega) for omega in self.action_values],
                "linear_speed": float(env.linear_speed),
            },
            "control_period_s": float(env.control_timestep),
            "circle": {"radius": radius, "center": [cx, cy]},
        }

    def make_gym_env(self):
        from circle_agent.tasks.turtlebot.gym_env import TurtleBotCircleEnv

        env = self.env_cfg
        return TurtleBotCircleEnv(
            discrete=True,
            n_actions=env.n_actions,
            obs=env.obs.name,
            history=env.history,
            position_scale=env.position_scale,
            max_steps=env.max_steps,
            **self.robot_kwargs(),
        )

    def save_video(self, evaluation: Evaluation, path: Path) -> Path:
        from circle_agent.tasks.turtlebot.video import save_video

        return save_video(evaluation, self.env_cfg, self.eval_cfg, path)

    def evaluation_figure(
        self, evaluation: Evaluation, path: Path, policy: TensorDictModuleBase, title: str
    ) -> Path:
        from circle_agent.common.plots import plot_trajectory  # matplotlib: when drawn

        goals = self.goals.goal[None] if evaluation.goals is None else evaluation.goals
        # The first commanded circle, and each one switched to.
        changed = np.r_[True, np.any(goals[1:] != goals[:-1], axis=1)]
        first, *more = (tuple(float(v) for v in goal) for goal in goals[changed])
        return plot_trajectory(
            evaluation.trajectory,
            path,
            radius=first[0],
            arena_half_width=self.env_cfg.arena_half_width,
            window_start=self.eval_cfg.window_start,
            title=title,
            center=first[1:],
            more_targets=tuple(more),
        )

    def oracle(self) -> CircleOracle:
        """The feedback controller of :mod:`.oracle` on this task's omega grid; it reads
        the true heading, so the observation must be one frame of position and heading."""
        if self.observation.entries != READS or self.observation.history != 1:
            raise ValueError(
                f"policy=oracle: needs the heading in the observation, env.obs=xy_heading "
                f"(got env.obs={self.env_cfg.obs.name})"
            )
        env = self.env_cfg
        return CircleOracle(self.action_values, env.radius, env.linear_speed, env.position_scale)

    def policy_map_input(self, positions: torch.Tensor) -> tuple[torch.Tensor, str]:
        """With a heading in the observation, each position is seen with the heading
        tangent to the evaluation circle (counter-clockwise), that of a robot already
        going round; with a history of positions, the robot came along that tangent at
        ``env.linear_speed``. The goal is the evaluation goal."""
        goal = torch.from_numpy(self.goals.goal)
        relative = positions - goal[1:].to(positions.dtype)
        r = relative.norm(dim=-1, keepdim=True).clamp(min=1e-6)
        tangent = torch.cat([-relative[:, 1:2], relative[:, 0:1]], dim=-1) / r
        goals = goal.expand(len(positions), 3)
        observation, history = self.observation, self.observation.history
        step = self.env_cfg.linear_speed * self.env_cfg.control_timestep
        frames = [
            observation({"position": positions - lag * step * tangent, "heading": tangent,
                         GOAL_KEY: goals})
            for lag in range(history - 1, -1, -1)
        ]
        if history > 1:
            note = f", the last {history} positions along the circle's tangent"
        else:
            note = ", heading tangent to the circle" if "heading" in observation.signals else ""
        return observation.finish(torch.cat(frames, dim=-1)), note

    def held_out_evaluators(self) -> dict[str, Evaluator]:
        """``goal.held_out``: for each circle, the evaluator of this task commanding it
        (``"R1.5_c0_0"``: radius 1.5 m about (0, 0); ``"outside_R5.5_c0_0"`` for a circle
        training never draws, :meth:`~.goals.CircleGoals.trained_on`), from the same start
        state."""
        evaluators = {}
        for radius, cx, cy in self.held_out:
            commanded = copy.copy(self)
            commanded.goals = self.goals.switched(float(radius), (float(cx), float(cy)))
            inside = self.goals.trained_on(np.array([radius, cx, cy], dtype=np.float32))
            name = f"{'' if inside else OUTSIDE_PREFIX}R{radius:g}_c{cx:g}_{cy:g}"
            evaluators[name] = commanded.make_evaluator()
        return evaluators

    def perturbations(self) -> dict[str, list[tuple[str, Perturbation]]]:
        """:data:`~.perturbations.SWEEP`: what a real robot adds, each at several strengths."""
        return SWEEP

    def perturbed_evaluator(self, perturbation: Perturbation) -> Evaluator:
        """The evaluation rollout under ``perturbation``, its noise drawn from seed 0: the
        same draws for every policy."""
        return MujocoEvaluator(self, perturbation)

    def held_out_figure(self, evaluations: dict[str, Evaluation], path: Path) -> Path:
        """Each held-out evaluation's path beside the circle it was commanded."""
        from circle_agent.common.plots import plot_commanded_circles  # matplotlib

        paths = {
            name: (
                evaluation.trajectory,
                tuple(float(v) for v in evaluation.goals[0]),
                evaluation.success,
            )
            for name, evaluation in evaluations.items()
        }
        won = sum(evaluation.success for evaluation in evaluations.values())
        return plot_commanded_circles(
            paths,
            path,
            arena_half_width=self.env_cfg.arena_half_width,
            window_start=self.eval_cfg.window_start,
            title=f"one policy, {len(paths)} commanded circles: circling on {won}",
        )

    def goal_functions(self) -> GoalFunctions | None:
        """With the goal in the observation (``goal.in_observation``): the circle the
        robot was driving at a state (:func:`~.goals.turning_circle`, valid where
        training could command it), the training reward and the policy observation,
        all about a given goal."""
        if not self.observation.goal_conditioned:
            return None
        return GoalFunctions(
            achieved_goal=functools.partial(turning_circle, goals=self.goals),
            reward=self.reward,
            observe=self.observation,
            goal_key=GOAL_KEY,
            motion_key="velocity",
            sensed_perturbed=bool(SENSED.intersection(self.randomized)),
        )

    def reward_profile(self) -> tuple[torch.Tensor, torch.Tensor, str]:
        """The reward along the x axis while driving along the circle (``+y``, turning at
        the circle's own yaw rate ``v / R``)."""
        env = self.env_cfg
        distance = torch.linspace(0.0, env.arena_half_width, 1001, dtype=torch.float64)
        position = torch.stack([distance, torch.zeros_like(distance)], dim=-1)
        velocity = torch.stack(
            [
                torch.zeros_like(distance),
                torch.full_like(distance, env.linear_speed),
                torch.full_like(distance, env.linear_speed / env.radius),
            ],
            dim=-1,
        )
        title = f"reward={self.reward_cfg.kind} " + ", ".join(
            f"{k}={v}" for k, v in self.reward_cfg.items() if k != "kind"
        )
        return distance, self.reward(position, velocity), title + " (driving along the circle)"


class MujocoEvaluator(Evaluator):
    """``eval.rollout=mujoco``: :class:`GreedyRollout` steps the physics directly, without
    the TorchRL evaluation env's overhead per step, on the same trajectory (bench row 8)."""

    def __init__(self, task: TurtleBotTask, perturbation: Perturbation | None = None) -> None:
        self.task = task
        switch = task.eval_cfg.get("goal_switch")
        if switch is not None:
            goal = np.array([switch.radius, *switch.center], dtype=np.float32)
            switch = (int(switch.step), goal)
        self._rollout = GreedyRollout(
            task.robot_kwargs(evaluation=True), task.action_values, task.observation, switch,
            perturbation,
        )

    def __call__(self, policy: TensorDictModuleBase, action_values: ActionValues) -> Evaluation:
        path = self._rollout(action_values, self.task.eval_cfg.steps)
        return self.task.evaluation_from_path(
            float(path.rewards.sum()), path.positions, path.headings, path.goals
        )

    def close(self) -> None:
        self._rollout.close()
