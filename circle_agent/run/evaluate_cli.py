"""The ``python -m circle_agent.evaluate`` CLI: a checkpoint's greedy evaluation.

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
from circle_agent.run.help import command_parser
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


_PARSER = command_parser(
    "python -m circle_agent.evaluate",
    "Greedy evaluation of a trained policy: eval.steps steps of one robot from the origin.\n"
    "Prints the metrics as one JSON line and writes eval.json and eval_trajectory.png\n"
    "(eval.video=true: eval_rollout.gif) beside the checkpoint. Exit code 2 and one line\n"
    "for a missing or unreadable checkpoint or a bad override.",
    [
        "python -m circle_agent.evaluate checkpoint=outputs/2026-12-12/10-00-00   # its best.pt",
        "python -m circle_agent.evaluate checkpoint=RUN_DIR/checkpoints/latest.pt eval.steps=5000",
        "MUJOCO_GL=osmesa python -m circle_agent.evaluate checkpoint=RUN_DIR eval.video=true",
    ],
)
_PARSER.add_argument(
    "overrides",
    nargs="*",
    metavar="key=value",
    help="checkpoint=PATH (a checkpoint file or a run dir: its checkpoints/best.pt), "
    "then any config key of the run, e.g. eval.steps=5000",
)


def main(argv: list[str] | None = None) -> int:
    """CLI entry point (``circle-agent-eval``); returns the exit code."""
    args = _PARSER.parse_args(sys.argv[1:] if argv is None else argv)
    try:
        checkpoint, overrides = _parse_overrides(args.overrides)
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
    if cfg.eval.video:
        save_video(result, cfg.env, cfg.eval, path.parent / "eval_rollout.gif")
    title = f"{path.name}: {result.metrics.label()}"
    task.evaluation_figure(result, path.parent / "eval_trajectory.png", policy, title)
    print(json.dumps(metrics))
    return 0
