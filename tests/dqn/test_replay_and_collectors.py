"""Replay buffers and collectors of each config option, in short real runs."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
import torch

from circle_agent.dqn.replay_buffer import (
    TRANSITION_KEYS,
    make_replay_buffer,
    replay_batches,
    transitions,
    update_priorities,
)
from circle_agent.run.checkpoint_reader import load_policy
from circle_agent.run.trainer import train
from tests.conftest import (
    REPO_ROOT,
    TINY_RUN,
    acts_with_the_learners_weights,
    agent_for,
    checkpoint_for,
    collector_for,
    compose_config,
    env_for,
    exploration_for,
    q_network_for,
)
from tests.dqn.test_agent import random_batch


def test_prioritized_buffer_takes_priorities_from_the_td_error():
    cfg = compose_config(["replay_buffer=prioritized", "replay_buffer.batch_size=64"])
    buffer = make_replay_buffer(cfg.replay_buffer)
    buffer.extend(random_batch(1000, 4, 21))
    agent = agent_for(cfg)
    batch = buffer.sample()
    assert torch.equal(batch["priority_weight"], torch.ones(64))  # all new: equal priorities
    agent.update(batch)
    update_priorities(buffer, batch)
    sampler = buffer.sampler
    alpha = cfg.replay_buffer.alpha
    expected = (batch["td_error"].squeeze(-1).double() + sampler.eps) ** alpha
    torch.testing.assert_close(sampler._priorities[batch["index"]], expected)
    # Untouched samples keep the priority they were stored with (the maximum then).
    untouched = torch.ones(1000, dtype=torch.bool)
    untouched[batch["index"]] = False
    assert torch.all(sampler._priorities[:1000][untouched] == 1.0)
    # New samples get the largest priority seen so far.
    index = buffer.extend(random_batch(10, 4, 21))
    assert torch.all(sampler._priorities[index] == max(1.0, float(expected.max())))


def test_prioritized_sampling_follows_the_priorities():
    cfg = compose_config(["replay_buffer=prioritized", "replay_buffer.batch_size=4000"])
    buffer = make_replay_buffer(cfg.replay_buffer)
    buffer.extend(random_batch(4, 4, 21))
    buffer.update_priority(torch.arange(4), torch.tensor([1.0, 1.0, 1.0, 2.0 ** (1 / 0.6)]))
    batch = buffer.sample()
    counts = torch.bincount(batch["index"], minlength=4).double()
    # Priorities 1, 1, 1, 2 after the exponent: the last is drawn 2/5 of the time.
    assert counts[3] / counts.sum() == pytest.approx(0.4, abs=0.03)
    weights = batch["priority_weight"]
    assert weights[batch["index"] == 3].max() == pytest.approx(2**-0.4, rel=1e-4)
    assert weights.max() == pytest.approx(1.0)


def test_batches_drawn_at_once_are_the_batches_drawn_one_by_one():
    cfg = compose_config(["replay_buffer.batch_size=64"])
    buffer = make_replay_buffer(cfg.replay_buffer)
    buffer.extend(random_batch(1000, 4, 21))
    torch.manual_seed(7)
    one_by_one = [buffer.sample() for _ in range(5)]
    torch.manual_seed(7)
    at_once = list(replay_batches(buffer, 5))
    assert len(at_once) == 5
    for expected, batch in zip(one_by_one, at_once, strict=True):
        assert batch.shape == (64,)
        assert torch.equal(batch["index"], expected["index"])
        assert (batch == expected).all()
    assert not torch.equal(at_once[0]["index"], at_once[1]["index"])


def test_the_storage_gathers_the_rows_torchrls_storage_gives():
    from torchrl.data import LazyTensorStorage

    from circle_agent.dqn.gathering_storage import GatheringStorage

    stored = random_batch(300, 4, 21)
    ours, torchrls = GatheringStorage(1000), LazyTensorStorage(1000)
    ours.set(torch.arange(300), stored)
    torchrls.set(torch.arange(300), stored)
    index = torch.tensor([299, 0, 17, 17, 150])
    rows = ours.get(index)
    assert rows.batch_size == (5,) and rows["next"].batch_size == (5,)
    assert set(rows.keys(True, True)) == set(stored.keys(True, True))
    assert (rows == torchrls.get(index)).all()
    assert (rows == stored[index]).all()
    for other in (3, slice(2, 6), [4, 1]):  # torchrl's own path
        assert (ours.get(other) == torchrls.get(other)).all()
    with pytest.raises(IndexError):  # a row the storage does not hold yet
        ours.get(torch.tensor([300]))


def test_prioritized_batches_are_drawn_after_each_priority_update():
    cfg = compose_config(["replay_buffer=prioritized", "replay_buffer.batch_size=500"])
    buffer = make_replay_buffer(cfg.replay_buffer)
    buffer.extend(random_batch(2, 4, 21))
    batches = replay_batches(buffer, 2)
    first = next(batches)
    assert (first["index"] == 1).float().mean() == pytest.approx(0.5, abs=0.1)
    buffer.update_priority(torch.tensor([0, 1]), torch.tensor([1e-6, 1.0]))
    second = next(batches)  # drawn with the new priorities: almost only index 1
    assert (second["index"] == 1).float().mean() > 0.95


def test_transitions_keep_only_what_dqn_needs():
    cfg = compose_config(["env.num_robots=4"])
    data = env_for(cfg).rollout(10, break_when_any_done=False)
    rows = transitions(data)
    assert rows.shape == (40,)
    assert set(rows.keys(True, True)) == set(TRANSITION_KEYS)
    # The collected data held more (positions, episode counters, ...), left out.
    assert set(data.keys(True, True)) > set(TRANSITION_KEYS)


def test_multi_collector_and_prioritized_buffer_train(tmp_path):
    cfg = compose_config(
        [
            *TINY_RUN,
            "collector=multi",
            "replay_buffer=prioritized",
            "logger=none",
            "env.num_robots=2",
        ]
    )
    summary = train(cfg, tmp_path)
    assert summary["frames"] >= cfg.collector.total_frames
    assert summary["updates"] > 0 and summary["evaluations"] >= 2
    assert (tmp_path / "checkpoints" / "best.pt").is_file()


def test_async_collector_acts_with_the_learners_weights():
    """The worker's policy is the learner's (weights and epsilon) from the next batch on."""
    assert acts_with_the_learners_weights(["collector=async"])


def test_async_weights_reach_the_worker_through_the_shared_snapshot_alone(monkeypatch):
    """The learner's weights reach the worker by the write into the shared snapshot;
    torchrl's weight-sync message (and its wait for the worker) is never sent."""
    from torchrl.collectors import MultiAsyncCollector

    sent = []
    monkeypatch.setattr(
        MultiAsyncCollector, "update_policy_weights_", lambda self, *a, **k: sent.append(a)
    )
    cfg = compose_config(["collector=async"])
    collector = collector_for(cfg, q_network_for(cfg))
    try:
        assert collector._worker_reads_snapshot
        collector.update_policy_weights_()
    finally:
        collector.shutdown()
    assert sent == []
    assert acts_with_the_learners_weights(["collector=async"])  # with nothing sent


def test_async_worker_collects_each_batch_with_one_set_of_weights():
    """Weights changed while the worker collects a batch reach the next batch only."""
    from torchrl.envs import ExplorationType, set_exploration_type

    from circle_agent.dqn.egreedy_policy import make_exploration_policy

    cfg = compose_config(
        [
            "collector=async",
            "collector.frames_per_batch=2048",  # long enough to be under way during the change
            "collector.total_frames=6144",
            "collector.init_random_frames=0",
            "exploration.eps_init=0.0",
            "exploration.eps_end=0.0",
        ]
    )
    q_network = q_network_for(cfg)
    collector = collector_for(cfg, make_exploration_policy(q_network, exploration_for(cfg)))

    def greedy(data):
        with set_exploration_type(ExplorationType.DETERMINISTIC), torch.no_grad():
            return q_network(data.select("observation").clone())["action"]

    try:
        batches = iter(collector)
        first = next(batches)  # the worker now collects the second batch
        assert torch.equal(first["action"], greedy(first))
        before = [p.detach().clone() for p in q_network.parameters()]
        with torch.no_grad():
            for parameter in q_network.parameters():
                parameter.normal_()
        second, third = next(batches), next(batches)
    finally:
        collector.shutdown()
    assert torch.equal(third["action"], greedy(third))  # the change, from the next batch on
    with torch.no_grad():
        for parameter, value in zip(q_network.parameters(), before, strict=True):
            parameter.copy_(value)
    assert torch.equal(second["action"], greedy(second))  # all of it with the old weights


@pytest.mark.parametrize("method", ["fork", pytest.param("spawn", marks=pytest.mark.slow)])
def test_workers_start_with_the_configured_method(method):
    """collector.start_method picks how the worker starts; the process's own setting stays."""
    import multiprocessing

    from circle_agent.dqn.egreedy_policy import make_exploration_policy

    before = multiprocessing.get_start_method(allow_none=True)
    cfg = compose_config(["collector=async", f"collector.start_method={method}"])
    agent = agent_for(cfg)
    policy = make_exploration_policy(agent.q_network, exploration_for(cfg))
    collector = collector_for(cfg, policy, total_frames=cfg.collector.frames_per_batch)
    try:
        assert multiprocessing.get_start_method(allow_none=True) == before
        popen = {type(proc._popen).__module__ for proc in collector.procs}
        assert popen == {f"multiprocessing.popen_{method}" + ("_posix" if method != "fork" else "")}
        assert next(iter(collector)).numel() == cfg.collector.frames_per_batch
    finally:
        collector.shutdown()


def test_async_collection_is_reproducible(tmp_path):
    """Collection overlaps the updates, yet the same seed gives the same run."""
    cfg = compose_config([*TINY_RUN, "collector=async", "logger=none", "env.num_robots=4"])
    evaluations, networks = [], []
    for run in ("a", "b"):
        summary = train(cfg, tmp_path / run)
        assert summary["frames"] >= cfg.collector.total_frames and summary["updates"] > 0
        assert torch.get_num_threads() == cfg.train.num_threads  # not the worker's thread too
        evaluations.append(summary["final_eval"])
        networks.append(load_policy(tmp_path / run / "checkpoints" / "latest.pt")[0])
    assert evaluations[0] == evaluations[1]
    second = dict(networks[1].named_parameters())
    for name, value in networks[0].named_parameters():
        assert torch.equal(value, second[name]), name


def test_replay_buffer_goes_into_the_checkpoint_when_asked(tmp_path):
    cfg = compose_config(["checkpoint.replay_buffer=true"])
    buffer = make_replay_buffer(cfg.replay_buffer)
    buffer.extend(random_batch(3000, 4, 21))
    agent = agent_for(cfg)
    checkpoint_for(agent, exploration_for(cfg), {}, cfg, buffer).save(tmp_path / "c.pt")
    restored = make_replay_buffer(cfg.replay_buffer)
    checkpoint = checkpoint_for(agent, exploration_for(cfg), {}, cfg, restored)
    checkpoint.load(tmp_path / "c.pt", components=["replay_buffer"])
    assert len(restored) == 3000
    assert torch.equal(restored[:3000]["observation"], buffer[:3000]["observation"])
    index = restored.extend(random_batch(5, 4, 21))
    assert index.tolist() == [3000, 3001, 3002, 3003, 3004]  # the writer goes on where it was


@pytest.mark.parametrize("collector", ["sync", "async"])
def test_logged_epsilon_follows_the_episodes_whichever_process_collects(tmp_path, collector):
    """Episode-driven epsilon is computed where the robots drive; the learner logs it."""
    from circle_agent.common.scalars import SCALARS_CSV, read_scalars

    cfg = compose_config(
        [
            *TINY_RUN,
            f"collector={collector}",
            "logger=none",
            "exploration=egreedy_episodes",
            "exploration.episodes=1",
            "collector.init_random_frames=0",
        ]
    )
    train(cfg, tmp_path)
    epsilon = [value for _, value in read_scalars(tmp_path / SCALARS_CSV)["train/epsilon"]]
    # 16 robots, 30-step episodes, 640 frames: every robot is in its second
    # episode at the end, where epsilon is 0.05 + 0.95 exp(-5).
    assert epsilon[-1] == pytest.approx(0.05 + 0.95 * math.exp(-5.0), rel=1e-5)


def test_async_worker_dies_with_a_killed_training_process():
    """SIGKILL leaves the trainer no chance to stop its worker: the kernel does it."""
    import os
    import signal
    import subprocess
    import sys
    import time

    script = (
        "from tests.conftest import collector_for, compose_config, exploration_for\n"
        "from tests.conftest import q_network_for\n"
        "from circle_agent.dqn.egreedy_policy import make_exploration_policy\n"
        "cfg = compose_config(['collector=async'])\n"
        "policy = make_exploration_policy(q_network_for(cfg), exploration_for(cfg))\n"
        "collector = collector_for(cfg, policy)\n"
        "print(*(proc.pid for proc in collector.procs), flush=True)\n"
        "import time; time.sleep(600)\n"
    )
    trainer = subprocess.Popen(
        [sys.executable, "-c", script], cwd=REPO_ROOT, stdout=subprocess.PIPE, text=True
    )
    workers = [int(pid) for pid in trainer.stdout.readline().split()]
    assert workers and all(_running(pid) for pid in workers)
    trainer.send_signal(signal.SIGKILL)
    trainer.wait(timeout=30)
    deadline = time.monotonic() + 30
    while any(_running(pid) for pid in workers) and time.monotonic() < deadline:
        time.sleep(0.1)
    survivors = [pid for pid in workers if _running(pid)]
    for pid in survivors:  # no orphan outlives a failed test
        os.kill(pid, signal.SIGKILL)
    assert not survivors


def _running(pid: int) -> bool:
    """Whether process ``pid`` exists and is not a zombie waiting to be reaped."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except FileNotFoundError:
        return False
    return stat.rpartition(")")[2].split()[0] != "Z"


@pytest.mark.parametrize("collector", ["async", "multi"])
def test_worker_collectors_keep_the_training_process_threads(collector):
    """train.num_threads stays the learner's: the workers do not take one of them."""
    from circle_agent.dqn.egreedy_policy import make_exploration_policy

    cfg = compose_config([f"collector={collector}"])
    before = torch.get_num_threads()
    torch.set_num_threads(2)
    try:
        policy = make_exploration_policy(q_network_for(cfg), exploration_for(cfg))
        collector = collector_for(cfg, policy, total_frames=cfg.collector.frames_per_batch)
        try:
            assert torch.get_num_threads() == 2
        finally:
            collector.shutdown()
    finally:
        torch.set_num_threads(before)
