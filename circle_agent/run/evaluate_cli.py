"""The ``python -m circle_agent.evaluate`` CLI: a checkpoint's greedy evaluation.

    python -m circle_agent.evaluate checkpoint=PATH [eval.steps=3000 ...]
    python -m circle_agent.evaluate checkpoint=RUN_DIR goal.radius=2 goal.center=[1,-1]
    python -m circle_agent.evaluate policy=oracle [out=DIR] [env.radius=2 ...]

``PATH`` is a checkpoint file, a run dir (its ``checkpoints/best.pt``) or ``latest``
(the newest run under ``outputs/``, its ``checkpoints/best.pt``).
Overrides use the config's dotted keys: ``goal.radius`` and ``goal.center``
command the circle the rollout drives and is measured about,
``eval.goal_switch='{step: 1000, radius: 1.5, center: [0, 0]}'`` switches to
another one mid-rollout. ``robustness=true`` drives the policy, and the task's
oracle beside it, under each perturbation of the task at several strengths
(``run/robustness.py``), prints that table and writes ``robustness.json`` and
``robustness.png``.
``policy=oracle`` evaluates the task's hand-written
controller instead (``Task.oracle``) on the config composed from ``conf/``
with the overrides (Hydra's ``group=option`` too), through the same
evaluation code; its files go to ``out`` (default ``outputs/oracle``). The
metrics are printed as one JSON object on the last stdout line and written
to ``eval.json`` (with the trajectory PNG ``eval_trajectory.png`` and its
positions ``eval_trajectory.csv``, columns ``x``, ``y``) beside the
checkpoint, or in ``out=DIR``; stderr names the files written. A missing or
unreadable checkpoint, or a bad override, exits
with code 2 and one line.
"""

from __future__ import annotations

import json
import sys
from collections.abc import Callable
from pathlib import Path
from typing import TypeVar

import numpy as np
from omegaconf import DictConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException

from circle_agent.dqn.network import oracle_actor, q_value_net
from circle_agent.run.checkpoint import CheckpointLoadError, resolve_checkpoint
from circle_agent.run.checkpoint_reader import load_policy, read_config
from circle_agent.run.cli import override_error
from circle_agent.run.config import CONF_DIR, GROUPS, ConfigError, validate
from circle_agent.run.help import command_parser
from circle_agent.tasks.registry import make_task

T = TypeVar("T")
ORACLE_OUT = Path("outputs/oracle")
"""Where ``policy=oracle`` writes its files unless ``out=DIR`` says otherwise."""


def parse_overrides(
    args: list[str], extra: tuple[str, ...] = ()
) -> tuple[dict[str, str], list[str]]:
    """(the CLI's own keys: checkpoint, policy, out and ``extra``; the config overrides)."""
    own, overrides = {}, []
    for arg in args:
        key, sep, value = arg.partition("=")
        if not sep:
            raise ConfigError(f"{arg!r}: expected key=value (e.g. checkpoint=PATH)")
        if key in ("checkpoint", "policy", "out", "robustness", *extra):
            own[key] = value
        else:
            overrides.append(arg)
    if own.get("robustness", "false") not in ("true", "false"):
        raise ConfigError(f"robustness: expected true or false (got {own['robustness']!r})")
    policy = own.get("policy", "checkpoint")
    if policy not in ("checkpoint", "oracle"):
        raise ConfigError(f"policy: expected checkpoint or oracle (got {policy!r})")
    if policy == "checkpoint" and not own.get("checkpoint"):
        raise ConfigError("checkpoint: missing; usage: checkpoint=PATH [key=value ...]")
    if policy == "oracle" and "checkpoint" in own:
        raise ConfigError("checkpoint: not used with policy=oracle")
    return own, overrides


def compose_config(overrides: list[str]) -> DictConfig:
    """The config composed from ``conf/`` with ``overrides``, as training composes it."""
    from hydra import compose, initialize_config_dir
    from hydra.errors import HydraException

    try:
        with initialize_config_dir(str(CONF_DIR), version_base=None):
            return compose("config", overrides=overrides)
    except HydraException as error:
        raise ConfigError(override_error(error)) from None


def _refuse_what_a_run_fixed(overrides: list[str]) -> None:
    """Refuse, in one line, an override a trained run's config cannot take: the choice of a
    config group's option (``loss=dqn``: the run chose it when it was composed) and Hydra's
    adding and deleting forms (``+key=``, ``~key``)."""
    groups = {group.name for group in GROUPS}
    for arg in overrides:
        key, _, value = arg.partition("=")
        if key.startswith(("+", "~")):
            raise ConfigError(f"{arg}: a trained run's config takes key=value for its own keys, "
                              "not Hydra's + or ~")
        if key == "experiment":
            raise ConfigError(f"{arg}: a preset of the training command; the trained run's "
                              "config was composed with its own")
        if key in groups and not value.startswith("{"):
            raise ConfigError(f"{key}={value}: a config group, which the trained run chose; "
                              f"set its keys instead ({key}.KEY=VALUE)")


def load(own: dict[str, str], overrides: list[str]):
    """(policy, cfg, task, dir for the files) of a checkpoint or of the task's oracle."""
    if own.get("policy") == "oracle":
        cfg = validate(compose_config(overrides), overrides)
        task = make_task(cfg)
        try:
            oracle = oracle_actor(task)
        except ValueError as error:
            raise ConfigError(str(error)) from None
        out = Path(own.get("out", ORACLE_OUT))
        out.mkdir(parents=True, exist_ok=True)
        return oracle, cfg, task, out, "oracle"
    path = resolve_checkpoint(own["checkpoint"])
    _refuse_what_a_run_fixed(overrides)
    cfg = OmegaConf.merge(read_config(path), OmegaConf.from_dotlist(overrides))
    validate(cfg, overrides)
    policy, cfg = load_policy(path, cfg)
    out = Path(own["out"]) if "out" in own else path.parent
    out.mkdir(parents=True, exist_ok=True)
    return policy, cfg, make_task(cfg), out, path.name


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
        "python -m circle_agent.evaluate policy=oracle out=outputs/oracle   # the reference",
        "python -m circle_agent.evaluate checkpoint=RUN_DIR robustness=true  # perturbations",
    ],
)
_PARSER.add_argument(
    "overrides",
    nargs="*",
    metavar="key=value",
    help="checkpoint=PATH (a checkpoint file, a run dir: its checkpoints/best.pt, or latest: "
    "the newest run under outputs/), "
    "or policy=oracle [out=DIR] (the task's hand-written controller on the config composed "
    "from conf/), then any config key of the run, e.g. eval.steps=5000",
)


def checked(work: Callable[[], T]) -> T | None:
    """``work()``, or ``None`` after the one-line error of a bad command (a missing or
    unreadable checkpoint, a bad key or value) on stderr."""
    try:
        return work()
    except (CheckpointLoadError, ConfigError) as error:
        print(f"error: {error}", file=sys.stderr)
    except OmegaConfBaseException as error:
        print(f"error: {override_error(error)}", file=sys.stderr)
    return None


def main(argv: list[str] | None = None) -> int:
    """CLI entry point (``circle-agent-eval``); returns the exit code."""
    args = _PARSER.parse_args(sys.argv[1:] if argv is None else argv)
    parsed = checked(lambda: parse_overrides(args.overrides))
    loaded = None if parsed is None else checked(lambda: load(*parsed))
    if loaded is None:
        return 2
    policy, cfg, task, out, name = loaded
    if parsed[0].get("robustness") == "true":
        return _robustness(policy, task, out)
    evaluator = task.make_evaluator()
    try:
        result = evaluator(policy, q_value_net(policy))
    finally:
        evaluator.close()
    metrics = result.as_dict()
    (out / "eval.json").write_text(json.dumps(metrics, indent=2) + "\n")
    if result.trajectory.ndim == 2:  # planar positions [T, 2]
        np.savetxt(
            out / "eval_trajectory.csv",
            result.trajectory,
            delimiter=",",
            header="x,y",
            comments="",
        )
    if cfg.eval.video:
        task.save_video(result, out / "eval_rollout.gif")
    title = f"{name}: {result.metrics.label()}"
    task.evaluation_figure(result, out / "eval_trajectory.png", policy, title)
    written = sorted(p.name for p in out.glob("eval*") if p.is_file())
    print(f"wrote {', '.join(written)} in {out}", file=sys.stderr)
    print(json.dumps(metrics))
    return 0


def _robustness(policy, task, out: Path) -> int:
    """``robustness=true``: the perturbation table printed, its JSON and figure written."""
    from circle_agent.run.robustness import robustness_figure, robustness_rows, robustness_table

    rows = robustness_rows(task, policy)
    (out / "robustness.json").write_text(json.dumps(rows, indent=2) + "\n")
    figure = robustness_figure(rows, out / "robustness.png")
    print(robustness_table(rows))
    print(f"wrote robustness.json, {figure.name} in {out}", file=sys.stderr)
    return 0
