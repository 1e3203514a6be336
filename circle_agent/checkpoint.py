"""Checkpoints of a run, written and read with ``torchrl.checkpoint``.

A checkpoint is one ``torchrl.checkpoint`` archive (a ZIP holding a JSON
manifest, TensorDict tensor payloads and JSON values): it is published
atomically (staged, then renamed) and reading it never unpickles objects.
Each run dir holds ``checkpoints/latest.pt`` (after every evaluation) and
``checkpoints/best.pt`` (the best evaluation: circling first, then the
lowest radius error), each beside the trajectory PNG of its evaluation.

Components: ``q_network`` (the greedy policy), ``loss`` (online and target
networks), ``target_updater`` (its counter), ``optimizer``, ``exploration``,
``counters``, ``config`` (the resolved config) and ``rng`` (Python, NumPy and
torch generators).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from omegaconf import DictConfig
from torchrl.checkpoint import Checkpoint, CheckpointError, GlobalRNGState
from torchrl.modules import QValueActor

from circle_agent.agent import Agent, make_q_network
from circle_agent.config import from_container, to_container

CHECKPOINT_DIR = "checkpoints"
LATEST = "latest.pt"
BEST = "best.pt"


class CheckpointLoadError(ValueError):
    """A checkpoint path that is missing, unreadable or not ours; names the path."""


def training_checkpoint(
    agent: Agent, exploration: Any, counters: dict[str, Any], cfg: DictConfig
) -> Checkpoint:
    """The set of components that make up a training checkpoint."""
    return Checkpoint(
        format="archive",
        q_network=agent.q_network,
        loss=agent.loss,
        target_updater=agent.target_updater,
        optimizer=agent.optimizer,
        exploration=exploration,
        counters=counters,
        config=to_container(cfg),
        rng=GlobalRNGState(),
    )


def resolve_checkpoint(path: str | Path) -> Path:
    """A checkpoint file from a file path or a run dir (its ``best.pt``)."""
    path = Path(path).expanduser()
    if path.is_dir():
        for candidate in (path / CHECKPOINT_DIR / BEST, path / BEST):
            if candidate.is_file():
                return candidate
        raise CheckpointLoadError(f"{path}: directory holds no {CHECKPOINT_DIR}/{BEST}")
    if not path.exists():
        raise CheckpointLoadError(f"{path}: no such checkpoint file")
    return path


def _load(path: Path, **components: Any) -> None:
    try:
        Checkpoint(**components).load(path, components=list(components))
    except (CheckpointError, OSError, ValueError, KeyError, RuntimeError) as error:
        reason = str(error).splitlines()[0] if str(error) else type(error).__name__
        raise CheckpointLoadError(f"{path}: not a readable checkpoint ({reason})") from error


def read_config(path: str | Path) -> DictConfig:
    """The resolved, typed config stored in a checkpoint."""
    path = resolve_checkpoint(path)
    config: dict[str, Any] = {}
    _load(path, config=config)
    return from_container(config)


def load_policy(path: str | Path) -> tuple[QValueActor, DictConfig]:
    """The greedy policy of a checkpoint (a run dir means its ``best.pt``) and its config.

    The policy is a TensorDict module that reads ``observation`` and writes
    ``action`` for ``make_env(cfg)``::

        policy, cfg = load_policy("outputs/2026-12-12/10-00-00")
        env = make_env(cfg)
        with set_exploration_type(ExplorationType.DETERMINISTIC):
            rollout = env.rollout(2000, policy)
    """
    path = resolve_checkpoint(path)
    cfg = read_config(path)
    q_network = make_q_network(cfg)
    _load(path, q_network=q_network)
    return q_network.eval(), cfg
