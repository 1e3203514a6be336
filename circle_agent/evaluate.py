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

import numpy as np
import torch
from omegaconf import DictConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException
from tensordict.nn import TensorDictModuleBase
from torchrl.envs import EnvBase, ExplorationType, set_exploration_type

from circle_agent.checkpoint import CheckpointLoadError, load_policy, resolve_checkpoint
from circle_agent.config import ConfigError, validate
from circle_agent.envs import make_env
from circle_agent.metrics import CircleMetrics, circle_metrics
from circle_agent.plots import plot_trajectory


@dataclass(frozen=True)
class Evaluation:
    """One greedy rollout: its return, circle metrics and the path it drove."""

    episode_return: float
    metrics: CircleMetrics
    positions: np.ndarray

    def as_dict(self) -> dict[str, float | int | bool]:
        """Flat metrics, JSON-ready: ``return`` plus the circle metrics."""
        return {"return": self.episode_return, **self.metrics.as_dict()}


@dataclass
class EvaluationHistory:
    """Evaluations of one run: the best so far and how reliably it keeps circling.

    Greedy DQN policies flicker; ``circling_rate`` is the share of evaluations,
    from the first ``circling`` one on, that circle.
    """

    count: int = 0
    first_circling: int | None = None
    """Index of the first circling evaluation."""
    circling_since_first: int = 0
    best_key: tuple[bool, float] | None = None

    def add(self, evaluation: Evaluation) -> bool:
        """Record an evaluation; ``True`` if it is the best so far."""
        metrics = evaluation.metrics
        if metrics.circling and self.first_circling is None:
            self.first_circling = self.count
        if self.first_circling is not None and metrics.circling:
            self.circling_since_first += 1
        self.count += 1
        # Circling beats not circling; then the lower radius error wins.
        key = (metrics.circling, -metrics.radius_error)
        is_best = self.best_key is None or key > self.best_key
        if is_best:
            self.best_key = key
        return is_best

    @property
    def circling_rate(self) -> float:
        if self.first_circling is None:
            return 0.0
        return self.circling_since_first / (self.count - self.first_circling)

    def state_dict(self) -> dict:
        return {
            "count": self.count,
            "first_circling": self.first_circling,
            "circling_since_first": self.circling_since_first,
            "best_key": None if self.best_key is None else list(self.best_key),
        }


def make_eval_env(cfg: DictConfig) -> EnvBase:
    """The evaluation environment: start at the origin facing +x, ``eval.steps`` long."""
    return make_env(cfg, evaluation=True)


def evaluate(policy: TensorDictModuleBase, env: EnvBase, cfg: DictConfig) -> Evaluation:
    """Roll ``policy`` out greedily for ``cfg.eval.steps`` steps (or until it leaves)."""
    with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
        rollout = env.rollout(cfg.eval.steps, policy, break_when_any_done=True)
    positions = torch.cat([rollout["position"][:1], rollout["next", "position"]]).numpy()
    ev = cfg.eval
    metrics = circle_metrics(
        positions[1:],
        radius=cfg.env.radius,
        window_start=ev.window_start,
        max_radius_error=ev.circling_max_radius_error,
        min_laps=ev.circling_min_laps,
    )
    episode_return = float(rollout["next", "reward"].sum())
    return Evaluation(episode_return=episode_return, metrics=metrics, positions=positions)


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
        policy, cfg = load_policy(path)
        cfg = OmegaConf.merge(cfg, OmegaConf.from_dotlist(overrides))
        validate(cfg)
    except (CheckpointLoadError, ConfigError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    except OmegaConfBaseException as error:
        print(f"error: override {str(error).splitlines()[0]}", file=sys.stderr)
        return 2
    env = make_eval_env(cfg)
    try:
        result = evaluate(policy, env, cfg)
    finally:
        env.close()
    metrics = result.as_dict()
    (path.parent / "eval.json").write_text(json.dumps(metrics, indent=2) + "\n")
    plot_trajectory(
        result.positions,
        path.parent / "eval_trajectory.png",
        radius=cfg.env.radius,
        arena_half_width=cfg.env.arena_half_width,
        window_start=cfg.eval.window_start,
        title=(
            f"{path.name}: radius error {metrics['radius_error']:.3f} m, "
            f"centre offset {metrics['center_offset']:.2f} m, laps {metrics['laps']:.2f}"
        ),
    )
    print(json.dumps(metrics))
    return 0


if __name__ == "__main__":
    sys.exit(main())
