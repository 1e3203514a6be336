"""Greedy evaluation rollouts, and the ``python -m circle_agent.evaluate`` CLI.

    python -m circle_agent.evaluate checkpoint=PATH [eval.steps=3000 ...]

``PATH`` is a checkpoint file or a run dir (its ``checkpoints/best.pt``).
Overrides use the config's dotted keys. The metrics are printed as one JSON
object on the last stdout line and written to ``eval.json`` (with the
trajectory PNG ``eval_trajectory.png``) beside the checkpoint. A missing or
unreadable checkpoint, or a bad override, exits with code 2 and one line.
"""

from __future__ import annotations

import json
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from omegaconf import DictConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException
from tensordict.nn import TensorDictModuleBase
from torchrl.envs import EnvBase, ExplorationType, set_exploration_type
from torchrl.modules import QValueActor

from circle_agent.checkpoint import (
    CheckpointLoadError,
    load_policy,
    read_config,
    resolve_checkpoint,
)
from circle_agent.config import ConfigError, validate
from circle_agent.envs import make_env
from circle_agent.envs.factory import maze_layout
from circle_agent.envs.greedy_rollout import GreedyRollout
from circle_agent.maze.evaluation import MazeMetrics, q_table, shortest_steps
from circle_agent.maze.pictures import plot_q_table
from circle_agent.metrics import CircleMetrics, circle_metrics
from circle_agent.plots import plot_trajectory
from circle_agent.video import render_rollout, save_gif


@dataclass(frozen=True)
class Evaluation:
    """One greedy rollout: its return, the task's metrics and the path it took.

    ``metrics`` is :class:`CircleMetrics` for the TurtleBot (success =
    ``circling``) or :class:`MazeMetrics` for a maze (success = ``optimal``).
    ``trajectory`` holds positions ``[T, 2]`` or maze states ``[T]``.
    """

    episode_return: float
    metrics: CircleMetrics | MazeMetrics
    trajectory: np.ndarray
    headings: np.ndarray | None = None
    """(cos, sin) of the heading per step, for rendering (the TurtleBot only)."""

    @property
    def success(self) -> bool:
        return self.metrics.success

    def as_dict(self) -> dict[str, float | int | bool]:
        """Flat metrics, JSON-ready: ``return`` plus the task's metrics."""
        return {"return": self.episode_return, **self.metrics.as_dict()}


@dataclass
class EvaluationHistory:
    """Evaluations of one run: the best so far and how reliably it keeps succeeding.

    Greedy DQN policies flicker; ``success_rate`` is the share of evaluations,
    from the first successful one on, that succeed (for the TurtleBot: the
    ``circling_rate``).
    """

    count: int = 0
    first_success: int | None = None
    """Index of the first successful evaluation."""
    successes_since_first: int = 0
    best_key: tuple[bool, float] | None = None

    def add(self, evaluation: Evaluation) -> bool:
        """Record an evaluation; ``True`` if it is the best so far."""
        if evaluation.success and self.first_success is None:
            self.first_success = self.count
        if self.first_success is not None and evaluation.success:
            self.successes_since_first += 1
        self.count += 1
        # Success beats failure; then the task's score (e.g. lower radius error) wins.
        key = (evaluation.success, evaluation.metrics.score)
        is_best = self.best_key is None or key > self.best_key
        if is_best:
            self.best_key = key
        return is_best

    @property
    def success_rate(self) -> float:
        if self.first_success is None:
            return 0.0
        return self.successes_since_first / (self.count - self.first_success)

    def state_dict(self) -> dict:
        return {
            "count": self.count,
            "first_success": self.first_success,
            "successes_since_first": self.successes_since_first,
            "best_key": None if self.best_key is None else list(self.best_key),
        }

    def load_state_dict(self, state: dict) -> None:
        self.count = state.get("count", 0)
        self.first_success = state.get("first_success")
        self.successes_since_first = state.get("successes_since_first", 0)
        best = state.get("best_key")
        self.best_key = None if best is None else (bool(best[0]), float(best[1]))


def make_eval_env(cfg: DictConfig) -> EnvBase:
    """The TorchRL evaluation environment: from the start state, ``eval.steps`` long."""
    return make_env(cfg, evaluation=True)


def _circle_evaluation(
    episode_return: float, positions: np.ndarray, headings: np.ndarray, cfg: DictConfig
) -> Evaluation:
    ev = cfg.eval
    metrics = circle_metrics(
        positions[1:],
        radius=cfg.env.radius,
        window_start=ev.window_start,
        max_radius_error=ev.circling_max_radius_error,
        min_laps=ev.circling_min_laps,
    )
    return Evaluation(episode_return, metrics, positions, headings)


def evaluate(policy: TensorDictModuleBase, env: EnvBase, cfg: DictConfig) -> Evaluation:
    """Roll ``policy`` out greedily in the TorchRL ``env`` for ``cfg.eval.steps`` steps
    (or until the episode ends)."""
    with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
        rollout = env.rollout(cfg.eval.steps, policy, break_when_any_done=True)
    rollout = rollout.reshape(-1)  # one episode; batched envs give [1, T]
    episode_return = float(rollout["next", "reward"].sum())
    if cfg.env.name == "maze":
        states = torch.cat([rollout["state"][:1], rollout["next", "state"]]).numpy()
        reached = bool(rollout["next", "terminated"][-1])
        layout = maze_layout(cfg.env)
        metrics = MazeMetrics(
            steps=len(rollout), reached_target=reached, shortest_steps=shortest_steps(layout)
        )
        return Evaluation(episode_return, metrics, states)
    positions = torch.cat([rollout["position"][:1], rollout["next", "position"]]).numpy()
    headings = torch.cat([rollout["heading"][:1], rollout["next", "heading"]]).numpy()
    return _circle_evaluation(episode_return, positions, headings, cfg)


class Evaluator:
    """Greedy evaluations of a policy, as ``eval.rollout`` chooses to step them.

    ``mujoco`` (the TurtleBot's default): :class:`GreedyRollout` steps the
    physics directly, about 8x faster than ``torchrl``, which rolls out
    ``make_env(evaluation=True)`` with ``env.rollout``. Both drive the same
    trajectory (``tests/test_greedy_rollout.py``). Mazes always use ``torchrl``.
    """

    def __init__(self, cfg: DictConfig) -> None:
        self.cfg = cfg
        direct = cfg.env.name != "maze" and cfg.eval.rollout.name == "mujoco"
        self._direct = GreedyRollout(cfg) if direct else None
        self._env = None if direct else make_eval_env(cfg)

    def __call__(self, policy: QValueActor) -> Evaluation:
        if self._direct is None:
            return evaluate(policy, self._env, self.cfg)
        path = self._direct(policy, self.cfg.eval.steps)
        return _circle_evaluation(
            float(path.rewards.sum()), path.positions, path.headings, self.cfg
        )

    def close(self) -> None:
        for engine in (self._direct, self._env):
            if engine is not None:
                engine.close()


def save_evaluation_figure(
    evaluation: Evaluation,
    path: Path,
    cfg: DictConfig,
    policy: TensorDictModuleBase,
    title: str,
) -> Path:
    """The picture of an evaluation: the driven path, or the maze's Q table."""
    if cfg.env.name == "maze":
        return plot_q_table(maze_layout(cfg.env), q_table(policy, maze_layout(cfg.env)), path)
    return plot_trajectory(
        evaluation.trajectory,
        path,
        radius=cfg.env.radius,
        arena_half_width=cfg.env.arena_half_width,
        window_start=cfg.eval.window_start,
        title=title,
    )


def save_video(evaluation: Evaluation, cfg: DictConfig, path: Path) -> Path:
    """A GIF of the rollout from the top camera (``eval.video``)."""
    frames = render_rollout(cfg, evaluation.trajectory, evaluation.headings)
    return save_gif(frames, path)


def _parse_overrides(args: list[str]) -> tuple[str, list[str]]:
    checkpoint, overrides = None, []
    for arg in args:
        key, sep, value = arg.partition("=")
        if not sep:
            raise ConfigError(f"{arg!r}: expected key=value (e.g. checkpoint=PATH)")
        if key == "checkpoint":
            checkpoint = value
        else:
            overrides.append(arg)
    if not checkpoint:
        raise ConfigError("checkpoint: missing; usage: checkpoint=PATH [key=value ...]")
    return checkpoint, overrides


def main(argv: list[str] | None = None) -> int:
    """CLI entry point (``circle-agent-eval``); returns the exit code."""
    try:
        checkpoint, overrides = _parse_overrides(sys.argv[1:] if argv is None else argv)
        path = resolve_checkpoint(checkpoint)
        cfg = OmegaConf.merge(read_config(path), OmegaConf.from_dotlist(overrides))
        validate(cfg)
        policy, cfg = load_policy(path, cfg)
    except (CheckpointLoadError, ConfigError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    except OmegaConfBaseException as error:
        print(f"error: override {str(error).splitlines()[0]}", file=sys.stderr)
        return 2
    evaluator = Evaluator(cfg)
    try:
        result = evaluator(policy)
    finally:
        evaluator.close()
    metrics = result.as_dict()
    (path.parent / "eval.json").write_text(json.dumps(metrics, indent=2) + "\n")
    if cfg.eval.video:
        save_video(result, cfg, path.parent / "eval_rollout.gif")
    save_evaluation_figure(
        result,
        path.parent / "eval_trajectory.png",
        cfg,
        policy,
        f"{path.name}: {result.metrics.label()}",
    )
    print(json.dumps(metrics))
    return 0


if __name__ == "__main__":
    sys.exit(main())
