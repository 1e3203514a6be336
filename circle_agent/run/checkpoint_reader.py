"""What a checkpoint holds, read back: its config, its progress and its greedy policy.

Apart from ``run/checkpoint.py``, which writes and finds checkpoints: a config
is rebuilt with the schemas of every config group (``run/config.py``), the
checkpoint group's among them.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

from omegaconf import DictConfig
from omegaconf.errors import OmegaConfBaseException

from circle_agent.dqn.agent import averaged_network
from circle_agent.dqn.network import make_q_network
from circle_agent.run.checkpoint import (
    AVERAGED,
    CheckpointLoadError,
    error_reason,
    load_components,
    resolve_checkpoint,
)
from circle_agent.run.config import from_container
from circle_agent.tasks.registry import make_task

if TYPE_CHECKING:
    from torchrl.modules import QValueActor


def read_config(path: str | Path) -> DictConfig:
    """The resolved, typed config stored in a checkpoint."""
    path = resolve_checkpoint(path)
    config: dict[str, Any] = {}
    load_components(path, config=config)
    try:
        return from_container(config)
    except (ValueError, KeyError, OmegaConfBaseException) as error:
        reason = error_reason(error)
        raise CheckpointLoadError(f"{path}: its config does not fit ({reason})") from None


def read_progress(path: str | Path) -> dict[str, Any]:
    """The ``progress`` component of a checkpoint (frames, counters, evaluation history)."""
    progress: dict[str, Any] = {}
    load_components(resolve_checkpoint(path), progress=progress)
    return progress


def load_policy(path: str | Path, cfg: DictConfig | None = None) -> tuple[QValueActor, DictConfig]:
    """The greedy policy of a checkpoint (a run dir means its ``best.pt``) and its config:
    its Q network, or with ``optim.ema`` that network's moving average, the one evaluated.

    ``cfg`` (default: the checkpoint's own) decides the network's shape; a
    checkpoint that does not fit it raises :class:`CheckpointLoadError`
    naming both shapes.

    The policy is a TensorDict module that reads ``observation`` and writes
    ``action`` for the task's env. A goal-conditioned policy (``goal=random``)
    takes the goal in its observation: the env of a config with another
    ``goal.radius`` and ``goal.center`` commands that circle::

        cfg = OmegaConf.merge(read_config(run), {"goal": {"radius": 2, "center": [1, -1]}})
        policy, cfg = load_policy("outputs/2026-12-12/10-00-00", cfg)
        env = make_task(cfg).make_env(evaluation=True)
        with set_exploration_type(ExplorationType.DETERMINISTIC):
            rollout = env.rollout(2000, policy)
    """
    path = resolve_checkpoint(path)
    cfg = read_config(path) if cfg is None else cfg
    task = make_task(cfg)
    q_network = make_q_network(
        cfg.network, task.observation_size, task.n_actions, task.position_frames
    )
    ema = cfg.optim.get("ema")
    if ema is None:
        load_components(path, q_network=q_network)
        return q_network.eval(), cfg
    # optim.ema: the policy is the online network's moving average.
    averaged = averaged_network(q_network, ema, cfg.optim.updates_per_batch)
    load_components(path, **{AVERAGED: averaged})
    return averaged.module.eval(), cfg
