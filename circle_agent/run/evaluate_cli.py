"""The ``python -m circle_agent.evaluate`` CLI: a checkpoint's greedy evaluation.

    python -m circle_agent.evaluate checkpoint=PATH [eval.steps=3000 ...]
    python -m circle_agent.evaluate checkpoint=RUN_DIR goal.radius=2 goal.center=[1,-1]

``PATH`` is a checkpoint file or a run dir (its ``checkpoints/best.pt``).
Overrides use the config's dotted keys: ``goal.radius`` and ``goal.center``
command the circle the rollout drives and is measured about,
``eval.goal_switch='{step: 1000, radius: 1.5, center: [0, 0]}'`` switches to
another one mid-rollout. The metrics are printed as one JSON object on the
last stdout line and written to ``eval.json`` (with the trajectory PNG
``eval_trajectory.png`` and its positions ``eval_trajectory.csv``, columns
``x``, ``y``) beside the checkpoint. A missing or
unreadable checkpoint, or a bad override, exits with code 2 and one line.
"""

from __future__ import annotations

import json
import sys

import numpy as np
from omegaconf import OmegaConf
from omegaconf.errors import OmegaConfBaseException

from circle_agent.dqn.network import q_value_net
from circle_agent.reporting.video import save_video
from circle_agent.run.checkpoint import (
    CheckpointLoadError,
    load_policy,
    read_config,
    resolve_checkpoint,
)
from circle_agent.run.config import ConfigError, validate
from circle_agent.tasks.registry import make_task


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
    task = make_task(cfg)
    evaluator = task.make_evaluator()
    try:
        result = evaluator(policy, q_value_net(policy))
    finally:
        evaluator.close()
    metrics = result.as_dict()
    (path.parent / "eval.json").write_text(json.dumps(metrics, indent=2) + "\n")
    if result.trajectory.ndim == 2:  # planar positions [T, 2]
        np.savetxt(
            path.parent / "eval_trajectory.csv",
            result.trajectory,
            delimiter=",",
            header="x,y",
            comments="",
        )
    if cfg.eval.video:
        save_video(result, cfg.env, cfg.eval, path.parent / "eval_rollout.gif")
    title = f"{path.name}: {result.metrics.label()}"
    task.evaluation_figure(result, path.parent / "eval_trajectory.png", policy, title)
    print(json.dumps(metrics))
    return 0
