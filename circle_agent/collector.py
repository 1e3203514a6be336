"""Data collectors: torchrl ``Collector`` (``collector=sync``) or ``MultiSyncCollector``."""

from __future__ import annotations

import functools

import torch
from omegaconf import DictConfig
from tensordict.nn import TensorDictModuleBase
from torchrl.collectors import Collector, MultiSyncCollector
from torchrl.envs import EnvBase

from circle_agent.envs import make_env


def _worker_env(cfg: DictConfig, seed: int) -> EnvBase:
    """Environment factory run inside a collector worker process.

    One torch thread per worker: with two cores, more threads only contend.
    """
    torch.set_num_threads(1)
    return make_env(cfg, seed=seed)


def make_collector(
    cfg: DictConfig,
    policy: TensorDictModuleBase,
    total_frames: int | None = None,
    start_frames: int = 0,
) -> Collector:
    """The configured collector of ``total_frames`` (default ``collector.total_frames``).

    ``start_frames`` > 0 continues a resumed run: the random-action warm-up
    only covers what is left of it, and the envs get a seed of their own.
    Environments are seeded when they are built (worker ``i`` with
    ``seed + i``), before the collector's first reset, so the very first
    episodes are reproducible too.
    """
    col = cfg.collector
    seed = cfg.seed + start_frames
    common = dict(
        frames_per_batch=col.frames_per_batch,
        total_frames=col.total_frames if total_frames is None else total_frames,
        init_random_frames=max(col.init_random_frames - start_frames, 0),
        device="cpu",
        storing_device="cpu",
    )
    if col.kind == "sync":
        return Collector(create_env_fn=make_env(cfg, seed=seed), policy=policy, **common)
    if col.kind == "multi":
        env_fns = [
            functools.partial(_worker_env, cfg, seed + worker) for worker in range(col.num_workers)
        ]
        return MultiSyncCollector(env_fns, policy=policy, **common)
    raise ValueError(f"collector.kind: unknown collector {col.kind!r}")
