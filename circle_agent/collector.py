"""Data collectors: torchrl ``Collector`` (``collector=sync``) or ``MultiSyncCollector``."""

from __future__ import annotations

import functools

import torch
from omegaconf import DictConfig
from tensordict.nn import TensorDictModuleBase
from torchrl.collectors import Collector, MultiSyncCollector
from torchrl.envs import EnvBase

from circle_agent.envs import make_env


def _worker_env(cfg: DictConfig) -> EnvBase:
    """Environment factory run inside a collector worker process.

    One torch thread per worker: with two cores, more threads only contend.
    """
    torch.set_num_threads(1)
    return make_env(cfg)


def make_collector(cfg: DictConfig, policy: TensorDictModuleBase) -> Collector:
    """The configured collector of ``collector.total_frames`` frames, seeded with ``cfg.seed``."""
    col = cfg.collector
    common = dict(
        frames_per_batch=col.frames_per_batch,
        total_frames=col.total_frames,
        init_random_frames=col.init_random_frames,
        device="cpu",
        storing_device="cpu",
    )
    if col.kind == "sync":
        collector = Collector(create_env_fn=make_env(cfg), policy=policy, **common)
    elif col.kind == "multi":
        env_fn = functools.partial(_worker_env, cfg)
        collector = MultiSyncCollector([env_fn] * col.num_workers, policy=policy, **common)
    else:
        raise ValueError(f"collector.kind: unknown collector {col.kind!r}")
    collector.set_seed(cfg.seed)
    return collector
