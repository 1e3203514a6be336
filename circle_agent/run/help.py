"""``--help`` for every command: argparse for the plain CLIs, a resolver for Hydra's.

:func:`command_parser` is argparse with the project's error style (one
``error: ...`` line, exit 2) and the examples shown under the options.
Hydra apps keep Hydra's ``--help``; their template (``conf/hydra/help/``)
lists only the groups the app uses, through the ``config_groups`` resolver,
since Hydra's own ``$APP_CONFIG_GROUPS`` lists every folder of ``conf/``
(the ``schema/`` groups and the other apps' groups included).
:func:`format_groups_only_where_asked` keeps Hydra from building those unused
lists, most of ``--help``'s time.
"""

from __future__ import annotations

import argparse
import sys
from typing import NoReturn

from omegaconf import OmegaConf


class _OneLineErrors(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:
        print(f"error: {message} (see {self.prog} --help)", file=sys.stderr)
        raise SystemExit(2)


def plain(docstring: str | None) -> str:
    """A module docstring as ``--help`` text: reST's double backquotes dropped."""
    return (docstring or "").replace("``", "").replace(":func:", "").replace(":class:", "")


def command_parser(prog: str, description: str, examples: list[str]) -> argparse.ArgumentParser:
    """An ``ArgumentParser`` whose help shows ``description`` and ``examples`` verbatim."""
    epilog = "examples:\n" + "\n".join(f"  {line}" for line in examples)
    return _OneLineErrors(
        prog=prog,
        description=description,
        epilog=epilog,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )


def config_groups(*groups: str) -> str:
    """``group: option, option`` lines for ``groups``, the options read from ``conf/``."""
    from circle_agent.run.config import CONF_DIR

    lines = []
    for group in groups:
        options = sorted(path.stem for path in (CONF_DIR / group).glob("*.yaml"))
        lines.append(f"  {group}: {', '.join(options)}")
    return "\n".join(lines)


OmegaConf.register_new_resolver("config_groups", config_groups, replace=True)


def format_groups_only_where_asked() -> None:
    """Patch Hydra's help (hydra-core 1.3) to list config groups only for a template
    that has ``$APP_CONFIG_GROUPS`` or ``$HYDRA_CONFIG_GROUPS``.

    ``Hydra.get_help`` formats both lists before it looks at the template, and
    each option of each group costs a deep copy of the whole ``ConfigStore``
    (about 195 of them here): 70% of a ``--help`` under ``cProfile``. The
    templates of ``conf/hydra/help/`` use neither; ``--hydra-help``'s does,
    and gets Hydra's own lists.
    """
    from hydra._internal.hydra import Hydra

    original = Hydra.get_help
    if getattr(original, "groups_only_where_asked", False):
        return

    def get_help(self, help_cfg, cfg, args_parser, resolve):
        if "CONFIG_GROUPS" in help_cfg.template:
            return original(self, help_cfg, cfg, args_parser, resolve)
        self.format_config_groups = lambda *args, **kwargs: ""
        try:
            return original(self, help_cfg, cfg, args_parser, resolve)
        finally:
            del self.format_config_groups

    get_help.groups_only_where_asked = True
    Hydra.get_help = get_help
