"""Interruption and resume, corrupt checkpoints, non-finite values, determinism, failing sweeps."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import torch
from torchrl.checkpoint import Checkpoint

from circle_agent.run.checkpoint import RunCheckpoints
from circle_agent.run.lock import LOCK_FILE
from circle_agent.run.trainer import NonFiniteError, Trainer, train
from tests.conftest import REPO_ROOT, command_env, compose_config, q_network_for, run_module

BUDGET = 12_288
RUN = [
    f"collector.total_frames={BUDGET}",
    "collector.init_random_frames=512",
    "eval.interval=4096",
    "eval.steps=100",
    "eval.window_start=20",
    "checkpoint.interval=1024",
    "optim.updates_per_batch=8",
    "train.progress_bar=false",
]


def start_training(run_dir: Path) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "circle_agent.train", *RUN, f"hydra.run.dir={run_dir}"],
        cwd=REPO_ROOT,
        env=command_env(),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def wait_for_step_checkpoints(run_dir: Path, count: int, process, timeout: float = 240) -> None:
    checkpoints = RunCheckpoints(run_dir)
    deadline = time.monotonic() + timeout
    while len(checkpoints.step_files()) < count:
        assert process.poll() is None, process.communicate()[1][-2000:]
        assert time.monotonic() < deadline, "no checkpoint appeared"
        time.sleep(0.2)


def wandb_ids(run_dir: Path) -> set[str]:
    return {path.name.rsplit("-", 1)[-1] for path in (run_dir / "wandb").glob("offline-run-*")}


def resume(run_dir: Path) -> tuple[subprocess.CompletedProcess, dict]:
    result = run_module("circle_agent.train", [f"resume={run_dir}"], REPO_ROOT, timeout=600)
    assert result.returncode == 0, result.stderr[-3000:]
    return result, json.loads((run_dir / "summary.json").read_text())


def test_sigterm_checkpoints_and_resume_continues_to_the_budget(tmp_path):
    run_dir = tmp_path / "run"
    process = start_training(run_dir)
    wait_for_step_checkpoints(run_dir, 1, process)
    process.send_signal(signal.SIGTERM)
    _, stderr = process.communicate(timeout=120)
    assert process.returncode == 128 + signal.SIGTERM
    assert f"resume={run_dir}" in stderr
    assert not (run_dir / LOCK_FILE).exists()  # released on the signal's stop
    stopped = json.loads((run_dir / "summary.json").read_text())
    assert 0 < stopped["frames"] < BUDGET
    newest = RunCheckpoints(run_dir).step_files()[0]
    assert newest.name == f"step-{stopped['frames']:010d}.pt"  # saved on the signal
    ids_before = wandb_ids(run_dir)

    _, summary = resume(run_dir)
    assert summary["frames"] == BUDGET
    assert summary["updates"] > stopped["updates"] and summary["episodes"] > stopped["episodes"]
    assert summary["resumed_from"] == str(newest)
    assert len(list((run_dir / "wandb").glob("offline-run-*"))) == 2
    assert wandb_ids(run_dir) == ids_before and len(ids_before) == 1  # the same wandb run
    assert (run_dir / ".hydra" / "overrides.yaml").read_text().count("checkpoint.interval")


def test_sigkill_then_a_corrupt_newest_checkpoint_falls_back(tmp_path):
    run_dir = tmp_path / "run"
    process = start_training(run_dir)
    wait_for_step_checkpoints(run_dir, 2, process)
    process.kill()
    process.communicate(timeout=60)
    assert process.returncode == -signal.SIGKILL
    assert (run_dir / LOCK_FILE).exists()  # left behind, its pid gone
    newest = RunCheckpoints(run_dir).resume_candidates()[0]
    newest.write_bytes(newest.read_bytes()[: newest.stat().st_size // 2])

    result, summary = resume(run_dir)
    assert f"skipping unreadable checkpoint {newest}" in result.stdout + result.stderr
    assert f"taking over the stale lock {run_dir / LOCK_FILE}" in result.stdout + result.stderr
    assert summary["resumed_from"] != str(newest)
    assert summary["frames"] == BUDGET


def test_resume_with_every_checkpoint_damaged_is_one_line_and_touches_nothing(tmp_path):
    from tests.conftest import TINY_RUN

    run_dir = tmp_path / "run"
    first = run_module(
        "circle_agent.train",
        [*TINY_RUN, "logger=none", "collector.total_frames=320", f"hydra.run.dir={run_dir}"],
        REPO_ROOT,
    )
    assert first.returncode == 0, first.stderr[-2000:]
    checkpoints = sorted((run_dir / "checkpoints").glob("*.pt"))
    assert checkpoints
    for path in checkpoints:
        path.write_bytes(path.read_bytes()[:100])  # half-written, every one
    before = {path: path.read_bytes() for path in run_dir.rglob("*") if path.is_file()}
    result = run_module(
        "circle_agent.train", [f"resume={run_dir}", "collector.total_frames=640"], REPO_ROOT
    )
    assert result.returncode == 2, result.stderr[-2000:]
    last = result.stderr.strip().splitlines()[-1]
    assert last.startswith("error: ") and str(run_dir) in last
    after = {path: path.read_bytes() for path in run_dir.rglob("*") if path.is_file()}
    assert after == before  # no file changed, none added


def test_resume_of_something_that_is_not_a_run_dir(tmp_path):
    plain = tmp_path / "plain"
    plain.mkdir()
    for target in (tmp_path / "missing", plain):
        result = run_module("circle_agent.train", [f"resume={target}"], REPO_ROOT, timeout=120)
        assert result.returncode == 2
        lines = result.stderr.strip().splitlines()
        assert len(lines) == 1 and f"resume={target}" in lines[0]
    assert list(plain.iterdir()) == []  # nothing written into it
    assert not (tmp_path / "missing").exists()


def short_cfg(*overrides: str):
    return compose_config(
        [
            "collector.total_frames=2048",
            "collector.init_random_frames=512",
            "eval.interval=1024",
            "eval.steps=50",
            "eval.window_start=10",
            "optim.updates_per_batch=4",
            "logger=none",
            "train.progress_bar=false",
            *overrides,
        ]
    )


def test_same_config_and_seed_give_identical_runs(tmp_path):
    weights, returns = [], []
    for index in range(2):
        trainer = Trainer(short_cfg("seed=3"), tmp_path / str(index), "det")
        summary = trainer.run()
        weights.append({k: v.clone() for k, v in trainer.agent.q_network.state_dict().items()})
        returns.append((summary["final_eval"]["return"], summary["episodes"], summary["updates"]))
    assert returns[0] == returns[1]
    for key in weights[0]:
        assert torch.equal(weights[0][key], weights[1][key]), key


def test_non_finite_loss_stops_with_the_last_good_state(tmp_path, monkeypatch):
    import circle_agent.dqn.replay_buffer as replay_module

    original = replay_module.transitions

    def poisoned(data):
        rows = original(data)
        rows["next", "reward"] = torch.full_like(rows["next", "reward"], float("nan"))
        return rows

    monkeypatch.setattr(replay_module, "transitions", poisoned)  # the one-step transitions
    with pytest.raises(NonFiniteError, match=r"the loss is NaN or infinite at \d+ frames"):
        train(short_cfg("loss.n_steps=1"), tmp_path)
    newest = RunCheckpoints(tmp_path).step_files()[0]
    q_network = q_network_for(short_cfg("loss.n_steps=1"))
    Checkpoint(q_network=q_network).load(newest, components=["q_network"])
    assert all(torch.isfinite(p).all() for p in q_network.parameters())


def test_a_run_that_fails_after_its_collector_started_stops_the_worker(tmp_path, monkeypatch):
    import multiprocessing

    import circle_agent.run.trainer as trainer_module

    def broken_logger(*args, **kwargs):
        raise OSError("no space left for the logs")

    monkeypatch.setattr(trainer_module, "make_logger", broken_logger)
    before = set(multiprocessing.active_children())
    with pytest.raises(OSError, match="no space left"):
        Trainer(short_cfg("collector=async"), tmp_path, "broken")
    assert set(multiprocessing.active_children()) <= before


def test_a_failing_job_does_not_stop_the_sweep(tmp_path):
    sweep_dir = tmp_path / "sweep"
    result = run_module(
        "circle_agent.train",
        [
            "-m",
            "optim.lr=0.001,-1,0.002",
            "collector.total_frames=1024",
            "collector.init_random_frames=512",
            "eval.interval=512",
            "eval.steps=40",
            "eval.window_start=10",
            "logger=none",
            "train.progress_bar=false",
            f"hydra.sweep.dir={sweep_dir}",
        ],
        REPO_ROOT,
        timeout=600,
    )
    assert result.returncode != 0
    assert (sweep_dir / "0" / "summary.json").is_file()
    assert (sweep_dir / "2" / "summary.json").is_file()  # ran after the failure
    assert not (sweep_dir / "1" / "summary.json").exists()
    assert "1 job(s) failed:" in result.stderr
    assert "optim.lr=-1" in result.stderr and "optim.lr must be > 0" in result.stderr


def test_the_sweep_callback_leaves_a_single_runs_failure_alone(capsys, monkeypatch):
    from hydra.core.utils import JobReturn, JobStatus
    from omegaconf import MISSING, OmegaConf

    from circle_agent.run import sweeps

    at_exit = []
    monkeypatch.setattr(sweeps.atexit, "register", at_exit.append)  # not at pytest's exit
    failures = sweeps.SweepFailures()
    failed = JobReturn(status=JobStatus.FAILED, _return_value=RuntimeError("boom"))
    single = OmegaConf.create({"hydra": {"job": {"num": MISSING, "override_dirname": ""}}})
    failures.on_job_end(single, failed)  # a single run has no job number
    assert failures.failures == [] and capsys.readouterr().err == ""
    swept = OmegaConf.create({"hydra": {"job": {"num": 3, "override_dirname": "seed=1"}}})
    failures.on_job_end(swept, failed)
    assert failures.failures == [(3, "seed=1", "RuntimeError: boom")]
    assert "job 3 (seed=1) failed: boom" in capsys.readouterr().err
    assert at_exit == [failures._report]  # the summary is due at exit
