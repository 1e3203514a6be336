"""Data collectors: torchrl ``Collector`` (``collector=sync``), ``MultiSyncCollector``
(``multi``), ``MultiAsyncCollector`` (``async``) or ``RayCollector`` (``ray``).

The ``collector`` config group (schemas, checks, builders) is :data:`COLLECTORS`;
torchrl is imported when a collector is built, so that the config loads without it.
A collector is given the task's env factory (``make_env(seed=...)``), never the
whole config.
"""

from __future__ import annotations

import contextlib
import ctypes
import functools
import multiprocessing
import os
import signal
import sys
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from enum import Enum
from typing import TYPE_CHECKING

import torch
from omegaconf import DictConfig

from circle_agent.common.options import Option, OptionGroup, require

if TYPE_CHECKING:
    from tensordict.nn import TensorDictModuleBase
    from torchrl.collectors import Collector, MultiSyncCollector
    from torchrl.collectors.distributed import RayCollector
    from torchrl.envs import EnvBase

    from circle_agent.dqn.snapshot_collector import SnapshotAsyncCollector

EnvFactory = Callable[..., "EnvBase"]
"""``make_env(seed=...)``: a seeded training env (the task's ``make_env``)."""

_PR_SET_PDEATHSIG = 1  # <linux/prctl.h>


def _worker_env(make_env: EnvFactory, seed: int, parent: int | None = None) -> EnvBase:
    """Environment factory run inside a collector worker process.

    One torch thread per worker: with two cores, more threads only contend.
    The worker's torch generator (epsilon-greedy draws) is seeded too.
    ``parent``: the pid of the training process that starts the worker.
    """
    torch.set_num_threads(1)
    torch.manual_seed(seed)
    if parent is not None and parent != os.getpid():
        _exit_with(parent)
    return make_env(seed=seed)


def _exit_with(parent: int) -> None:
    """Have Linux kill this process when ``parent``, the process that started it, dies.

    A training process killed with SIGKILL cannot stop its collector workers,
    and torchrl's workers would go on waiting for it, holding its stdout,
    stderr and memory. Nothing to do on other systems.
    """
    if not sys.platform.startswith("linux"):
        return
    libc = ctypes.CDLL(None, use_errno=True)
    if libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL) != 0:
        raise OSError(ctypes.get_errno(), "prctl(PR_SET_PDEATHSIG) failed")
    if os.getppid() != parent:  # it died before the call
        os._exit(1)


def _worker_envs(
    make_env: EnvFactory, num_workers: int, seed: int, parent: int | None = None
) -> list:
    """One environment factory per worker, worker ``i`` seeded with ``seed + i``."""
    return [
        functools.partial(_worker_env, make_env, seed + worker, parent)
        for worker in range(num_workers)
    ]


@contextlib.contextmanager
def start_method(method: str) -> Iterator[None]:
    """``multiprocessing``'s start method set to ``method`` for the block, then restored.

    torchrl's multi-process collectors take the global start method when one
    is set and ``spawn`` otherwise, and they read it only while starting
    their workers, so setting it around their construction is enough and
    leaves the rest of the process (other libraries, later collectors) as it was.
    """
    previous = multiprocessing.get_start_method(allow_none=True)
    multiprocessing.set_start_method(method, force=True)
    try:
        yield
    finally:
        multiprocessing.set_start_method(previous, force=True)


def _sync(col, make_env, policy, seed, common) -> Collector:
    from torchrl.collectors import Collector

    return Collector(create_env_fn=make_env(seed=seed), policy=policy, **common)


def _workers(col: DictConfig, make_env: EnvFactory, seed: int) -> dict:
    """Arguments of torchrl's worker collectors: the seeded env factories and the
    thread count, which they would otherwise set in this process to their own guess
    (threads minus one per worker: train.num_threads=2 with one worker gave 1)."""
    envs = _worker_envs(make_env, col.num_workers, seed, os.getpid())
    return dict(create_env_fn=envs, num_threads=torch.get_num_threads())


def _multi(col, make_env, policy, seed, common) -> MultiSyncCollector:
    from torchrl.collectors import MultiSyncCollector

    with start_method(col.start_method.name):
        return MultiSyncCollector(policy=policy, **_workers(col, make_env, seed), **common)


def _async(col, make_env, policy, seed, common) -> SnapshotAsyncCollector:
    from circle_agent.dqn.snapshot_collector import SnapshotAsyncCollector

    # The learner's weights go to the worker right before it starts a
    # batch, never while it collects (see conf/collector/async.yaml).
    with start_method(col.start_method.name):
        return SnapshotAsyncCollector(policy=policy, **_workers(col, make_env, seed), **common)


def collected_frames(col: DictConfig) -> int:
    """``collector.total_frames`` rounded up to whole batches: what a run collects.

    torchrl collects whole batches and rounds ``total_frames`` up itself, with
    a warning; the collectors are handed the rounded budget instead, so the
    default (200,000 frames of 256-frame batches: 200,192) collects the same
    frames without the warning.
    """
    return _whole_batches(col.total_frames, col.frames_per_batch)


def _whole_batches(frames: int, batch: int) -> int:
    return -(-frames // batch) * batch


def make_collector(
    col: DictConfig,
    make_env: EnvFactory,
    policy: TensorDictModuleBase,
    seed: int,
    total_frames: int | None = None,
    start_frames: int = 0,
) -> Collector:
    """The configured collector of ``total_frames`` (default :func:`collected_frames`;
    either is handed to torchrl rounded up to whole batches).

    ``start_frames`` > 0 continues a resumed run: the random-action warm-up
    only covers what is left of it, and the envs get a seed of their own.
    Environments are seeded when they are built (worker ``i`` with
    ``seed + start_frames + i``), before the collector's first reset, so the
    very first episodes are reproducible too.
    """
    budget = collected_frames(col) if total_frames is None else total_frames
    if budget <= 0:  # torchrl reads a budget <= 0 as endless collection
        raise ValueError(f"a collector needs frames to collect, got total_frames={budget}")
    common = dict(
        frames_per_batch=col.frames_per_batch,
        total_frames=_whole_batches(budget, col.frames_per_batch),
        init_random_frames=max(col.init_random_frames - start_frames, 0),
        device="cpu",
        storing_device="cpu",
    )
    return COLLECTORS.build(col, make_env, policy, seed + start_frames, common)


def sync_weights(collector: Collector) -> None:
    """Send the learner's weights to collectors that need them pushed after each
    batch (``multi``, ``ray``); ``sync`` shares them and ``async`` takes its
    snapshot itself, between two of its batches."""
    from torchrl.collectors import MultiSyncCollector
    from torchrl.collectors.distributed import RayCollector

    if isinstance(collector, MultiSyncCollector | RayCollector):
        collector.update_policy_weights_()


def _ray(
    col: DictConfig, make_env: EnvFactory, policy: TensorDictModuleBase, seed: int, common: dict
) -> RayCollector:
    """``collector=ray``: one torchrl ``Collector`` per Ray actor, batches gathered in sync.

    Each actor builds its environment (seed ``seed + i``) and gets a copy of
    the policy; ``update_policy_weights_()`` sends the learner's weights
    (epsilon included) to every actor.
    """
    from torchrl.collectors.distributed import RayCollector

    env_fns = _worker_envs(make_env, col.num_workers, seed)
    init = {"address": col.address} if col.address else {}
    collector = RayCollector(
        env_fns,
        policy=policy,
        sync=True,
        num_collectors=col.num_workers,
        # The actors' output stays in Ray's session logs (/tmp/ray/session_latest/logs):
        # Ray prefixes every line with the collector's multi-line repr.
        ray_init_config={"include_dashboard": False, "log_to_driver": False, **init},
        remote_configs={"num_cpus": col.num_cpus_per_worker, "num_gpus": 0},
        **common,
    )
    # Start the weight sync from the learner's policy before the first batch.
    collector.update_policy_weights_(policy)
    return collector


# ---------------------------------------------------------------- the collector group


class StartMethod(Enum):
    """How ``collector=multi|async`` start their worker processes (``multiprocessing``).

    ``forkserver`` is not offered: torchrl 0.14's collector worker exits before reporting
    ready when started through a fork server (``collector=multi`` then waits on it).
    """

    fork = "fork"
    spawn = "spawn"


@dataclass
class CollectorConfig:
    """``collector=sync``: torchrl ``Collector`` over one environment."""

    kind: str = "sync"
    frames_per_batch: int = 256
    total_frames: int = 200_000
    init_random_frames: int = 1_024
    num_workers: int = 1


@dataclass
class WorkerCollectorConfig(CollectorConfig):
    """``collector=multi|async``: torchrl ``MultiSyncCollector``/``MultiAsyncCollector``."""

    kind: str = "multi"
    num_workers: int = 2
    start_method: StartMethod = StartMethod.fork
    """``fork``: a worker starts in a fraction of a second; ``spawn`` re-imports torch,
    torchrl and dm_control in every worker (seconds); torchrl's own default is ``spawn``."""


@dataclass
class RayCollectorConfig(CollectorConfig):
    """``collector=ray``: torchrl ``RayCollector``, ``num_workers`` collectors as Ray actors."""

    kind: str = "ray"
    num_workers: int = 2
    address: str | None = None
    """Ray cluster to join (``auto``, ``HOST:PORT``); ``None``: ``RAY_ADDRESS`` or a local Ray."""
    num_cpus_per_worker: float = 1.0


def _check_frames(col: DictConfig) -> None:
    require(col.frames_per_batch >= 1, "collector.frames_per_batch", ">= 1", col.frames_per_batch)
    require(
        col.total_frames >= col.frames_per_batch,
        "collector.total_frames",
        f">= collector.frames_per_batch = {col.frames_per_batch}",
        col.total_frames,
    )
    require(
        col.init_random_frames >= 0, "collector.init_random_frames", ">= 0", col.init_random_frames
    )
    require(col.num_workers >= 1, "collector.num_workers", ">= 1", col.num_workers)


def _check_async(col: DictConfig) -> None:
    require(col.num_workers == 1, "collector.num_workers", "1 for collector=async", col.num_workers)


def _check_ray(col: DictConfig) -> None:
    require(
        col.frames_per_batch % col.num_workers == 0,
        "collector.frames_per_batch",
        f"a multiple of collector.num_workers = {col.num_workers}",
        col.frames_per_batch,
    )


COLLECTORS = OptionGroup(
    "collector",
    {
        "sync": Option(CollectorConfig, _sync),
        "multi": Option(WorkerCollectorConfig, _multi),
        "async": Option(WorkerCollectorConfig, _async, _check_async),
        "ray": Option(RayCollectorConfig, _ray, _check_ray),
    },
    check=_check_frames,
)
