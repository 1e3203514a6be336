"""The keys of the app's structured configs, and the line for a key that is none of them.

Shared by the CLI's reading of Hydra's errors (``run/cli.py``) and the config's own checks
(``run/config.py``), so that both name a missing key the same way.
"""

from __future__ import annotations

import difflib


def schema_keys(schema: str) -> list[str]:
    """The keys of the structured config named ``schema`` among those the app registered
    with Hydra's ``ConfigStore`` (every group option's schema and the root's)."""
    from hydra.core.config_store import ConfigStore
    from omegaconf import DictConfig, OmegaConf

    keys: set[str] = set()
    pending: list = [ConfigStore.instance().repo]
    while pending:
        item = pending.pop()
        if isinstance(item, dict):
            pending.extend(item.values())
        elif isinstance(item, DictConfig):  # a schema, or a dataclass field of one
            kind = OmegaConf.get_type(item)
            if kind is not None and kind.__name__ == schema:
                keys.update(str(key) for key in item)
            pending.extend(
                item._get_node(key) for key in item if OmegaConf.is_dict(item._get_node(key))
            )
        elif (node := getattr(item, "node", None)) is not None:
            pending.append(node)
    return sorted(keys)


def no_such_key(key: str, schema: str) -> str:
    """``key`` (dotted, e.g. ``optim.lrr``) is not a field of the structured config named
    ``schema``: the key, its near miss and the keys there are."""
    parent, _, leaf = key.rpartition(".")
    known = schema_keys(schema)
    where = f" in {parent}" if parent else ""
    text = f"{key}: no such key{where}"
    if close := difflib.get_close_matches(leaf, known, n=1):
        text += f" (did you mean {parent + '.' if parent else ''}{close[0]}?)"
    return f"{text}; the keys{where}: {', '.join(known)}" if known else text
