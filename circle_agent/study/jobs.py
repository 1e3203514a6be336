"""What a study's job dir holds, read back from the files the training app writes.

A job dir ``<study dir>/<arm>/seed<k>/`` has ``.hydra/overrides.yaml`` (the
job's overrides), ``.hydra/config.yaml`` (its composed config) and, once the
run has ended, ``summary.json``. A job is *finished* when ``summary.json`` is
valid and the run reached its budget (``frames >= collector.total_frames``)
or stopped at its first success (``train.stop_when``); a run stopped by a
signal writes ``summary.json`` too, with fewer frames, and is *unfinished*.
A job dir whose recorded overrides are not the ones the study asks for is a
*mismatch*: it was made by another command and is never reused. So is one whose
recorded config is not what its overrides compose to now (``config_difference``):
made before a default changed, it would pass the old default's numbers off as the
new one's.
"""

from __future__ import annotations

import csv
import hashlib
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from circle_agent.common.scalars import SCALARS_CSV, read_scalars
from circle_agent.study.spec import NEUTRAL_KEYS, StudyError, parse_overrides

SUMMARY = "summary.json"
OVERRIDES = Path(".hydra") / "overrides.yaml"
CONFIG = Path(".hydra") / "config.yaml"
SUMMARY_KEYS = {
    "frames": (int,),
    "episodes": (int,),
    "wall_time_s": (int, float),
    "first_circling_frames": (int, type(None)),
    "first_circling_wall_time_s": (int, float, type(None)),
    "circling_rate": (int, float),
    "final_eval": (dict,),
}
FINAL_EVAL_KEYS = {"radius_error", "center_offset", "circling"}

MISSING, FINISHED, UNFINISHED, DAMAGED, MISMATCH = (
    "missing", "finished", "unfinished", "damaged", "mismatch"
)


@dataclass
class Job:
    """One job dir and what was found in it."""

    path: Path
    state: str
    reason: str = ""
    summary: dict[str, Any] | None = None
    config: dict[str, Any] | None = None

    @property
    def finished(self) -> bool:
        return self.state == FINISHED


def _as_dict(overrides: list[str], where: str) -> dict[str, Any]:
    values = {}
    for override in parse_overrides(overrides, where):
        key = override.get_key_element()
        if override.key_or_group not in NEUTRAL_KEYS:
            values[key] = override.value()
    return values


def override_difference(recorded: list[str], asked: list[str], where: str) -> str | None:
    """The first override that differs between a job's record and the study's ask."""
    old, new = _as_dict(recorded, where), _as_dict(asked, "the study")
    for key in [*new, *(key for key in old if key not in new)]:
        if key not in old:
            return f"{key}={new[key]} is asked but was not set"
        if key not in new:
            return f"{key}={old[key]} was set but is not asked"
        if old[key] != new[key]:
            return f"{key}={old[key]} was set, {key}={new[key]} is asked"
    return None


CONFIG_KEYS_IGNORED = {"seed", *NEUTRAL_KEYS}
"""Keys a job's config may differ in from its arm's: the study sets ``seed`` per job."""


def _flat(node: Any, prefix: str = "") -> dict[str, Any]:
    if not isinstance(node, dict):
        return {prefix: node}
    flat: dict[str, Any] = {}
    for key, value in node.items():
        flat.update(_flat(value, f"{prefix}.{key}" if prefix else str(key)))
    return flat


def _resolved(config: Any) -> Any:
    """A config with its interpolations resolved (``position_scale: ${.radius}`` becomes
    the radius), so that two ways of writing one value compare equal; unchanged when an
    interpolation does not resolve outside the run (a Hydra-only resolver)."""
    from omegaconf import OmegaConf
    from omegaconf.errors import OmegaConfBaseException

    if not isinstance(config, dict):
        return config
    try:
        return OmegaConf.to_container(OmegaConf.create(config), resolve=True)
    except OmegaConfBaseException:
        return config


def _set_keys(config: Any) -> dict[str, Any]:
    """The flat keys of a resolved config that have a value: a null key is left out, so a
    key added later with a null default (an option that is off) changes nothing before it."""
    return {key: value for key, value in _flat(_resolved(config)).items() if value is not None}


def _canonical(value: Any) -> Any:
    """A number as a float (``3`` and ``3.0`` are one value to the run), else the value."""
    if isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    return value


def config_difference(recorded: Any, composed: dict[str, Any]) -> str | None:
    """The first key whose value differs between a job's recorded config and the one
    its overrides compose to now (``seed``, neutral and null keys aside), or None."""
    old, new = _set_keys(recorded), _set_keys(composed)
    for key in sorted((old.keys() | new.keys()) - CONFIG_KEYS_IGNORED):
        if key not in old:
            return f"{key} is {new[key]!r} now and absent there"
        if key not in new:
            return f"{key} was {old[key]!r} and is absent now"
        if old[key] != new[key]:
            return f"{key} was {old[key]!r} and is {new[key]!r} now"
    return None


def config_digest(composed: dict[str, Any]) -> str:
    """A short hash of a resolved config, ``seed``, neutral and null keys aside (as
    in :func:`config_difference`), numbers as floats: equal for the jobs of one arm and
    for identical jobs of two arms, and different once a default or an override changes."""
    flat = {key: _canonical(value) for key, value in _set_keys(composed).items()
            if key not in CONFIG_KEYS_IGNORED}
    text = json.dumps(flat, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def _read_yaml(path: Path) -> Any:
    try:
        return yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError, UnicodeDecodeError):
        return None


def read_summary(path: Path) -> tuple[dict[str, Any] | None, str]:
    """A job's ``summary.json`` checked for the keys a study reads, or the reason it is not."""
    try:
        summary = json.loads((path / SUMMARY).read_text())
    except FileNotFoundError:
        return None, f"no {SUMMARY}"
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as error:
        return None, f"{SUMMARY} is not valid JSON ({error})"
    if not isinstance(summary, dict):
        return None, f"{SUMMARY} is not a JSON object"
    for key, types in SUMMARY_KEYS.items():
        if key not in summary or isinstance(summary[key], bool) or (
            not isinstance(summary[key], types)
        ):
            return None, f"{SUMMARY} has no valid {key!r}"
    missing = FINAL_EVAL_KEYS - set(summary["final_eval"])
    if missing:
        return None, f"{SUMMARY}: final_eval has no {sorted(missing)[0]!r}"
    return summary, ""


def _budget(config: Any) -> tuple[int, bool, int] | None:
    """``(collector.total_frames, stops at first success, env.num_robots)`` of a config."""
    try:
        budget = int(config["collector"]["total_frames"])
        stops = str(config["train"]["stop_when"]) != "never"
        robots = int(config["env"]["num_robots"])
    except (TypeError, KeyError, ValueError):
        return None
    return budget, stops, robots


def stops_at_success(job: Job) -> bool:
    return str(job.config["train"]["stop_when"]) != "never"


def budget_frames(job: Job) -> int:
    return int(job.config["collector"]["total_frames"])


def num_robots(job: Job) -> int:
    return max(int(job.config["env"]["num_robots"]), 1)


def inspect_job(path: Path, asked: list[str]) -> Job:
    """The state of the job dir ``path`` for a job with overrides ``asked``."""
    if not path.exists():
        return Job(path, MISSING)
    recorded = _read_yaml(path / OVERRIDES)
    if not isinstance(recorded, list):
        return Job(path, DAMAGED, f"no readable {OVERRIDES}")
    try:
        difference = override_difference(recorded, asked, str(path / OVERRIDES))
    except StudyError as error:
        return Job(path, DAMAGED, str(error))
    if difference:
        return Job(path, MISMATCH, difference)
    config = _read_yaml(path / CONFIG)
    facts = _budget(config)
    if facts is None:
        return Job(path, DAMAGED, f"no readable {CONFIG}")
    summary, reason = read_summary(path)
    if summary is None:
        state = UNFINISHED if reason == f"no {SUMMARY}" else DAMAGED
        return Job(path, state, reason, config=config)
    budget, stops, _ = facts
    success = bool(summary["final_eval"]["circling"])
    if summary["frames"] < budget and not (stops and success):
        reason = f"stopped at {summary['frames']} of {budget} frames"
        return Job(path, UNFINISHED, reason, summary, config)
    return Job(path, FINISHED, "", summary, config)


def set_aside(path: Path) -> Path:
    """Rename an unfinished or damaged job dir to ``<dir>.incomplete-<n>`` (n unused)."""
    n = 1
    while (target := path.with_name(f"{path.name}.incomplete-{n}")).exists():
        n += 1
    path.rename(target)
    return target


def read_series(path: Path, names: set[str]) -> dict[str, list[tuple[int, float]]]:
    """``{name: [(step, value), ...]}`` of the named scalars in a job's ``scalars.csv``;
    a row that does not parse is skipped, a missing or unreadable file gives empty lists."""
    try:
        series = read_scalars(path / SCALARS_CSV, bad_rows=[])
    except (OSError, UnicodeDecodeError, csv.Error):
        series = {}
    return {name: series.get(name, []) for name in names}
