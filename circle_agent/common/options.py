"""Config groups as registries: each option's schema, builder and checks in one entry.

A wing that builds a config group declares it once as an :class:`OptionGroup`
beside the code it builds, e.g. ``EXPLORATIONS`` in ``dqn/exploration.py``:
option name -> :class:`Option` (dataclass schema, builder, checks). The option
name is written there and in its YAML (``conf/<group>/<name>.yaml`` stores its
schema as ``/schema/<group>@_here_: <name>``). ``run/config.py`` registers
every group's schemas with Hydra, validates a composed config group by group
and rebuilds a saved config, all from these registries.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from omegaconf import DictConfig, ListConfig


class ConfigError(ValueError):
    """A configuration value that makes no sense; the message names the field."""


def require(ok: bool, key: str, rule: str, value: Any) -> None:
    """Raise :class:`ConfigError` ``"<key> must be <rule> (got <value>)"`` unless ``ok``."""
    if not ok:
        raise ConfigError(f"{key} must be {rule} (got {value!r})")


def require_finite(key: str, node: Any) -> None:
    """Every float in ``node`` (a value, a list or a group, walked) is finite: NumPy,
    torch and MuJoCo take ``nan`` and ``inf`` without a word, or fail deep inside."""
    if isinstance(node, DictConfig):
        for name in node:
            if not node._get_node(name)._is_missing():
                require_finite(f"{key}.{name}", node[name])
    elif isinstance(node, ListConfig):
        for index, item in enumerate(node):
            require_finite(f"{key}[{index}]", item)
    elif isinstance(node, float):
        require(math.isfinite(node), key, "a finite number", node)


@dataclass(frozen=True)
class Option:
    """One option of a config group: its schema, what builds it, what checks it."""

    schema: type
    build: Callable[..., Any] | None = None
    check: Callable[[DictConfig], None] | None = None
    """Checks a type cannot express; raises :class:`ConfigError` naming the key."""


@dataclass(frozen=True)
class OptionGroup:
    """A config group: ``name`` (``cfg.<name>``), the field naming the option
    (``tag``; ``None`` for a group of one schema) and its options."""

    name: str
    options: dict[str, Option]
    tag: str | None = "kind"
    check: Callable[[DictConfig], None] | None = None
    """Checks shared by every option of the group (run before the option's own)."""

    def option(self, group_cfg: DictConfig) -> Option:
        """The option a composed group names (its tag), or the group's only one."""
        if self.tag is None:
            return next(iter(self.options.values()))
        value = group_cfg.get(self.tag)
        if value not in self.options:
            raise ConfigError(
                f"{self.name}.{self.tag}: unknown option {value!r} "
                f"(one of {', '.join(self.options)})"
            )
        return self.options[value]

    def schema_of(self, data: dict[str, Any]) -> type:
        """The schema of a saved group (plain data): by its tag, else the first one."""
        if self.tag is not None and data.get(self.tag) in self.options:
            return self.options[data[self.tag]].schema
        return next(iter(self.options.values())).schema

    def validate(self, group_cfg: DictConfig) -> None:
        require_finite(self.name, group_cfg)
        if self.check is not None:
            self.check(group_cfg)
        check = self.option(group_cfg).check
        if check is not None:
            check(group_cfg)

    def build(self, group_cfg: DictConfig, *args: Any, **kwargs: Any) -> Any:
        """What the option's builder makes of the group (and the builder's other inputs)."""
        builder = self.option(group_cfg).build
        if builder is None:
            raise ConfigError(f"{self.name}: option {group_cfg.get(self.tag)!r} builds nothing")
        return builder(group_cfg, *args, **kwargs)
