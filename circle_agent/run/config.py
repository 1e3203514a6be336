"""The root config: composition, registration with Hydra, validation, saving.

Each config group's schema, checks and builder live beside the code the
group builds, as an :class:`~circle_agent.common.options.OptionGroup`
(``GROUPS`` below lists them). Every group option is registered in Hydra's
``ConfigStore`` under ``schema/<group>/<name>``; each YAML option starts with
``defaults: [/schema/<group>@_here_: <name>]``. Hydra then rejects unknown
keys, wrong types and unknown options at start-up, naming the key.
:func:`validate` runs each group's checks (ranges, orderings) and raises
:class:`ConfigError` with a one-line message naming the field.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from enum import Enum
from pathlib import Path
from typing import Any

from hydra.core.config_store import ConfigStore
from omegaconf import MISSING, DictConfig, OmegaConf

from circle_agent.common.options import ConfigError, OptionGroup, require, require_finite
from circle_agent.dqn.agent import LOSSES, OPTIMS, LossConfig, OptimConfig
from circle_agent.dqn.collector import COLLECTORS, CollectorConfig
from circle_agent.dqn.exploration import EXPLORATIONS, ExplorationConfig
from circle_agent.dqn.network import NETWORKS, NetworkConfig
from circle_agent.dqn.replay_buffer import REPLAY_BUFFERS, ReplayBufferConfig
from circle_agent.reporting.run_figures import FiguresConfig, check_figures
from circle_agent.run.checkpoint import CHECKPOINTS, CheckpointConfig
from circle_agent.run.loggers import LOGGERS, LoggerConfig
from circle_agent.run.schema_keys import no_such_key
from circle_agent.tasks.base import EnvConfig
from circle_agent.tasks.evaluation import EVAL, EvalConfig
from circle_agent.tasks.registry import (
    GOALS,
    REWARDS,
    TASKS,
    GoalConfig,
    RewardConfig,
    refuse_unread_groups,
)

__all__ = ["CONF_DIR", "GROUPS", "Config", "ConfigError", "from_container", "validate"]

CONF_DIR = Path(__file__).resolve().parents[2] / "conf"
"""The project's ``conf/`` directory (the package is installed editable)."""

GROUPS: tuple[OptionGroup, ...] = (
    TASKS,
    REWARDS,
    GOALS,
    EXPLORATIONS,
    NETWORKS,
    LOSSES,
    OPTIMS,
    REPLAY_BUFFERS,
    COLLECTORS,
    EVAL,
    CHECKPOINTS,
    LOGGERS,
)
"""Every config group with options, in the order :func:`validate` checks them."""


class StopWhen(Enum):
    """``circling`` (or ``success``): stop at the first successful evaluation."""

    never = "never"
    circling = "circling"
    success = "success"


@dataclass
class TrainConfig:
    """Loop-level settings that belong to no component."""

    stop_when: StopWhen = StopWhen.never
    num_threads: int = 1
    progress_bar: bool = True


@dataclass
class Config:
    """The root config that ``conf/config.yaml`` composes."""

    seed: int = 0
    env: EnvConfig = MISSING
    reward: RewardConfig = MISSING
    goal: GoalConfig = MISSING
    network: NetworkConfig = MISSING
    loss: LossConfig = MISSING
    exploration: ExplorationConfig = MISSING
    collector: CollectorConfig = MISSING
    replay_buffer: ReplayBufferConfig = MISSING
    optim: OptimConfig = MISSING
    logger: LoggerConfig = MISSING
    eval: EvalConfig = MISSING
    checkpoint: CheckpointConfig = MISSING
    train: TrainConfig = field(default_factory=TrainConfig)
    figures: FiguresConfig = field(default_factory=FiguresConfig)
    resume: str | None = None


def register_group(store: ConfigStore, group: OptionGroup) -> None:
    """Store each option's schema as ``schema/<group>/<option>``."""
    for name, option in group.options.items():
        store.store(group=f"schema/{group.name}", name=name, node=option.schema)


def register_configs() -> None:
    """Register the training's root schema and every group schema with Hydra
    (idempotent; the talks' apps register their own roots, ``maze/config.py`` and
    ``noise/config.py``)."""
    store = ConfigStore.instance()
    store.store(name="config_schema", node=Config)
    for group in GROUPS:
        register_group(store, group)


def _is_run_dir(path: str | None) -> bool:
    return bool(path) and (Path(path).expanduser() / "checkpoints").is_dir()


def _run_dir_or(resume: str | None, default: str) -> str:
    """``hydra.run.dir``: the resumed run's own dir, else the timestamped default.

    A ``resume=`` that is not a run dir gets the default, so Hydra writes
    nothing into it; the job then stops with a one-line error.
    """
    return str(resume) if _is_run_dir(resume) else default


def _output_subdir(resume: str | None, stamp: str) -> str:
    """``hydra.output_subdir``: keep a resumed run's original ``.hydra`` files."""
    return f".hydra/resume-{stamp}" if _is_run_dir(resume) else ".hydra"


register_configs()
OmegaConf.register_new_resolver("run_dir_or", _run_dir_or, replace=True)
OmegaConf.register_new_resolver("output_subdir", _output_subdir, replace=True)


def refuse_added_keys(cfg: DictConfig, overrides: list[str]) -> None:
    """Raise :class:`ConfigError` for a ``+key=value`` override whose key its schema does not
    have: Hydra adds it to the composed config, and nothing would read it. ``+group=option``
    (an option of a config group of ``conf/`` added to the defaults) passes."""
    for override in overrides:
        key = override.partition("=")[0]
        if not key.startswith("+") or (CONF_DIR / key.lstrip("+").partition("/")[0]).is_dir():
            continue
        key = key.lstrip("+")
        parent_key, _, leaf = key.rpartition(".")
        parent = OmegaConf.select(cfg, parent_key) if parent_key else cfg
        schema = OmegaConf.get_type(parent) if OmegaConf.is_dict(parent) else None
        if dataclasses.is_dataclass(schema) and leaf not in {
            f.name for f in dataclasses.fields(schema)
        }:
            raise ConfigError(no_such_key(key, schema.__name__))


def validate(cfg: DictConfig, overrides: list[str] | None = None) -> DictConfig:
    """Check the values a schema cannot; raise :class:`ConfigError` naming the field.

    ``overrides`` (the command line's): one of a group the task is not built from
    (``reward`` or ``goal`` for the maze) is refused by name.
    """
    missing = [key for key in (*(group.name for group in GROUPS), "seed", "train", "figures")
               if key not in cfg or OmegaConf.is_missing(cfg, key)]
    if missing:  # deleted on the command line (~optim, ~seed)
        raise ConfigError(f"{missing[0]}: missing; it needs a value (was it deleted with "
                          f"~{missing[0]}?)")
    refuse_unread_groups(cfg.env, overrides or [])
    refuse_added_keys(cfg, overrides or [])
    for group in GROUPS:
        if group is EVAL and cfg.eval.video:
            task = TASKS.option(cfg.env).build
            require(
                task.renders_video,
                "eval.video",
                f"false for env {cfg.env.name} (nothing to render)",
                cfg.eval.video,
            )
        group.validate(cfg[group.name])
    require(0 <= cfg.seed < 2**32, "seed", ">= 0 and < 2**32 (NumPy's seed range)", cfg.seed)
    require(cfg.train.num_threads >= 1, "train.num_threads", ">= 1", cfg.train.num_threads)
    require_finite("figures", cfg.figures)
    check_figures(cfg.figures)
    return cfg


def to_container(cfg: DictConfig) -> dict[str, Any]:
    """The resolved config as plain JSON-compatible data (enums as names)."""
    return OmegaConf.to_container(cfg, resolve=True, enum_to_str=True)


def from_container(data: dict[str, Any]) -> DictConfig:
    """Rebuild a typed config from :func:`to_container` output (e.g. a checkpoint)."""
    cfg = OmegaConf.structured(Config)
    for group in GROUPS:
        value = data.get(group.name, {})
        cfg[group.name] = OmegaConf.merge(OmegaConf.structured(group.schema_of(value)), value)
    names = {group.name for group in GROUPS}
    rest = {key: value for key, value in data.items() if key not in names}
    return OmegaConf.merge(cfg, rest)
