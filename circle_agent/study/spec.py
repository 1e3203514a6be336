"""A named study, ``conf/study/<name>.yaml``, and the study's command line.

The file::

    seeds: 10                  # seeds 0..9 for every arm ...
    seed_set: tuning           # optional: tuning (seeds from 0) or confirmation (from 100)
    overrides: [logger=none]   # optional: training overrides of every arm
    reference: default         # optional: the arm the others are compared to (else the first)
    arms:
      default: []              # arm name -> its training overrides
      obs_xy: [env.obs=xy]
      one_robot: {overrides: [env.num_robots=1], seeds: 5}   # ... unless an arm has fewer

Arm names are folder names (letters, digits, ``_ . -``). The command line
``STUDY [study.dir=PATH] [study.seeds=N] [study.seed_set=tuning|confirmation]
[study.arms=[a,b]] [study.reference=ARM] [study.reps=N] [study.launch=false]
[study.reuse=CSV|[CSV,...]] [OVERRIDE ...]``: ``study.reference`` compares the arms with
another of them than the file's ``reference``; every other
override goes to every training job, after the study's and the arm's (the last value of a key wins);
``hydra.*`` and ``hydra/...`` overrides (a launcher) are passed on too.
Overrides are parsed with Hydra's own override parser.

Seed sets: a default is chosen on the ``tuning`` seeds (0, 1, ...) and confirmed once,
after the choice, on the ``confirmation`` seeds (100, 101, ...), which no one looks at
while choosing. A job dir is named by its seed (``seed100``).
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import yaml
from hydra.core.override_parser.overrides_parser import OverridesParser
from hydra.core.override_parser.types import Override
from hydra.errors import HydraException

from circle_agent.reporting.statistics import REPS

REPO_ROOT = Path(__file__).resolve().parents[2]
STUDY_CONF_DIR = REPO_ROOT / "conf" / "study"
DEFAULT_ROOT = Path("outputs") / "studies"
ARM_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]*$")
RESERVED_ARM_NAMES = {"figures"}
"""Folders of the study dir that are not arms."""
OWNED_KEYS = {"seed", "resume", "hydra.sweep.dir", "hydra.sweep.subdir"}
"""Set by the study for each job; not accepted as overrides."""
NEUTRAL_KEYS = {"train.progress_bar", "eval.overlap_frames", "eval.precise_max_radius_error"}
"""Training keys that change nothing a run does: the progress bar, when a forked
evaluation's result is taken in (its numbers are those of one between batches), and the
threshold of a precise circle (the study applies its own to every row it makes, and
records it in the row)."""
STUDY_KEYS = {"seeds", "seed_set", "overrides", "reference", "arms", "description"}
SEED_SETS = {"tuning": 0, "confirmation": 100}
"""The first seed of each named seed set."""


class StudyError(ValueError):
    """A bad study file or command line; the message is one line."""


@dataclass(frozen=True)
class Arm:
    name: str
    overrides: tuple[str, ...]
    seeds: int
    first_seed: int = 0
    """The first of the arm's ``seeds`` consecutive seeds (its seed set's)."""

    @property
    def seed_range(self) -> range:
        return range(self.first_seed, self.first_seed + self.seeds)


@dataclass(frozen=True)
class Study:
    name: str
    path: Path
    arms: tuple[Arm, ...]
    reference: str
    description: str = ""

    def arm(self, name: str) -> Arm:
        return next(arm for arm in self.arms if arm.name == name)


@dataclass
class Options:
    """The ``study.*`` keys of the command line, and the overrides it passes on."""

    dir: Path
    seeds: int | None = None
    seed_set: str | None = None
    arms: list[str] | None = None
    reference: str | None = None
    reps: int = REPS
    launch: bool = True
    reuse: list[Path] = field(default_factory=list)
    training: list[str] = field(default_factory=list)
    hydra: list[str] = field(default_factory=list)


def parse_overrides(overrides: list[str], where: str) -> list[Override]:
    """Hydra's parse of ``overrides``; a bad one is a :class:`StudyError` naming it."""
    parser = OverridesParser.create()
    parsed = []
    for text in overrides:
        if not isinstance(text, str):
            raise StudyError(f"{where}: override {text!r} is not a string")
        try:
            (override,) = parser.parse_overrides([text])
        except HydraException as error:
            raise StudyError(f"{where}: bad override {text!r}: {error}") from None
        parsed.append(override)
    return parsed


def _single_values(overrides: list[str], where: str) -> list[str]:
    for text, override in zip(overrides, parse_overrides(overrides, where), strict=True):
        key = override.key_or_group
        if override.is_sweep_override():
            raise StudyError(f"{where}: {text!r} is a sweep; a study sweeps seeds only")
        if key in OWNED_KEYS:
            raise StudyError(f"{where}: {key} is set by the study (use study.seeds=N)")
    return list(overrides)


def _positive_int(value: Any, where: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise StudyError(f"{where} must be a positive integer (got {value!r})")
    return value


def _arm(name: Any, body: Any, seeds: int, path: Path) -> Arm:
    where = f"{path}: arms.{name}"
    if not isinstance(name, str) or not ARM_NAME.match(name) or name in RESERVED_ARM_NAMES:
        raise StudyError(f"{path}: arm name {name!r} is not a plain folder name")
    if isinstance(body, dict):
        unknown = set(body) - {"overrides", "seeds"}
        if unknown:
            raise StudyError(f"{where}: unknown key {sorted(unknown)[0]!r}")
        seeds = _positive_int(body.get("seeds", seeds), f"{where}.seeds")
        body = body.get("overrides")
    body = [] if body is None else body
    if not isinstance(body, list):
        raise StudyError(f"{where} must be a list of overrides or {{overrides, seeds}}")
    return Arm(name, tuple(_single_values(body, where)), seeds)


def _first_seed(name: Any, where: str) -> int:
    if name not in SEED_SETS:
        raise StudyError(f"{where} must be one of {', '.join(SEED_SETS)} (got {name!r})")
    return SEED_SETS[name]


def available_studies() -> str:
    return ", ".join(sorted(path.stem for path in STUDY_CONF_DIR.glob("*.yaml"))) or "none"


def load_study(name: str) -> Study:
    """``conf/study/<name>.yaml`` as a :class:`Study` (its overrides put in each arm's)."""
    if not name or "/" in name or name.startswith("."):
        raise StudyError(f"bad study name {name!r}")
    path = STUDY_CONF_DIR / f"{name}.yaml"
    if not path.is_file():
        shown = path.relative_to(REPO_ROOT)
        raise StudyError(f"no study {name!r}: {shown} does not exist "
                         f"(studies: {available_studies()})")
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as error:
        raise StudyError(f"{path}: not valid YAML ({str(error).splitlines()[0]})") from None
    if not isinstance(data, dict):
        raise StudyError(f"{path}: expected a mapping with seeds and arms")
    unknown = set(data) - STUDY_KEYS
    if unknown:
        raise StudyError(f"{path}: unknown key {sorted(unknown)[0]!r}")
    seeds = _positive_int(data.get("seeds"), f"{path}: seeds")
    first_seed = _first_seed(data.get("seed_set", "tuning"), f"{path}: seed_set")
    shared = data.get("overrides") or []
    if not isinstance(shared, list):
        raise StudyError(f"{path}: overrides must be a list")
    shared = _single_values(shared, f"{path}: overrides")
    arms_data = data.get("arms")
    if not isinstance(arms_data, dict) or not arms_data:
        raise StudyError(f"{path}: arms must be a non-empty mapping of name -> overrides")
    arms = []
    for arm_name, body in arms_data.items():
        arm = _arm(arm_name, body, seeds, path)
        arms.append(Arm(arm.name, (*shared, *arm.overrides), arm.seeds, first_seed))
    reference = data.get("reference", arms[0].name)
    if reference not in arms_data:
        raise StudyError(f"{path}: reference {reference!r} is not an arm")
    return Study(name, path, tuple(arms), reference, str(data.get("description", "")))


def parse_command_line(study: Study, args: list[str]) -> tuple[Study, Options]:
    """The study with ``study.arms``/``study.seeds`` applied, and the other options."""
    options = Options(dir=DEFAULT_ROOT / study.name)
    passed_on = []
    for text, override in zip(args, parse_overrides(args, "command line"), strict=True):
        key, value = override.key_or_group, override.value()
        if not key.startswith("study."):
            passed_on.append((text, override))
        elif key == "study.dir":
            options.dir = Path(str(value))
        elif key == "study.seeds":
            options.seeds = _positive_int(value, "study.seeds")
        elif key == "study.seed_set":
            _first_seed(value, "study.seed_set")
            options.seed_set = str(value)
        elif key == "study.reference":
            options.reference = str(value)
        elif key == "study.reps":
            options.reps = _positive_int(value, "study.reps")
        elif key == "study.launch":
            if not isinstance(value, bool):
                raise StudyError(f"study.launch must be true or false (got {value!r})")
            options.launch = value
        elif key == "study.reuse":
            paths = value if isinstance(value, list) else [value]
            if not paths:
                raise StudyError("study.reuse: name at least one results.csv")
            options.reuse = [Path(str(path)) for path in paths]
        elif key == "study.arms":
            names = [str(name) for name in (value if isinstance(value, list) else [value])]
            if not names:
                raise StudyError("study.arms: name at least one arm")
            missing = [name for name in names if name not in {a.name for a in study.arms}]
            if missing:
                raise StudyError(f"study.arms: no arm {missing[0]!r} in {study.path}")
            options.arms = list(dict.fromkeys(names))
        else:
            raise StudyError(f"unknown option {key} (study.dir, study.seeds, study.seed_set, "
                             "study.arms, study.reference, study.reps, study.launch, "
                             "study.reuse)")
    for text, override in passed_on:
        if override.is_hydra_override():
            if override.key_or_group in OWNED_KEYS:
                raise StudyError(f"command line: {override.key_or_group} is set by the study")
            options.hydra.append(text)
        else:
            options.training.append(text)
    _single_values(options.training, "command line")
    # The arms named, in the order named (they run, and are tabled, in that order).
    arms = list(study.arms) if options.arms is None else [study.arm(n) for n in options.arms]
    if options.seeds is not None:
        arms = [replace(arm, seeds=min(arm.seeds, options.seeds)) for arm in arms]
    if options.seed_set is not None:
        arms = [replace(arm, first_seed=SEED_SETS[options.seed_set]) for arm in arms]
    reference = study.reference
    if options.reference is not None:
        if options.reference not in {a.name for a in arms}:
            raise StudyError(f"study.reference: {options.reference!r} is not one of the arms "
                             f"run ({', '.join(a.name for a in arms)})")
        reference = options.reference
    elif reference not in {a.name for a in arms}:
        reference = arms[0].name
    selected = Study(study.name, study.path, tuple(arms), reference, study.description)
    return selected, options


def merged(overrides: list[str]) -> dict[str, str]:
    """Overrides by key, the last one of a key winning (the order Hydra applies them)."""
    by_key: dict[str, str] = {}
    for text, override in zip(overrides, parse_overrides(overrides, "overrides"), strict=True):
        by_key.pop(override.get_key_element(), None)
        by_key[override.get_key_element()] = text
    return by_key


def job_overrides(arm: Arm, options: Options) -> list[str]:
    """The training overrides of every job of ``arm`` (seed apart), in order."""
    return list(merged([*arm.overrides, *options.training]).values())
