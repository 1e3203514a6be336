"""``resume=`` of a finished run ends at once; a budget override extends the same run;
any other override beside ``resume=`` is refused."""

from __future__ import annotations

import json
import re
import warnings
from pathlib import Path

import pytest
from omegaconf import OmegaConf

from circle_agent.dqn.collector import collected_frames
from circle_agent.dqn.egreedy_policy import make_exploration_policy
from circle_agent.run.checkpoint import RunCheckpoints
from circle_agent.run.checkpoint_reader import read_config
from circle_agent.run.lock import LOCK_FILE
from circle_agent.run.resume import Resume, ResumeError, check_overrides, prepare_resume
from circle_agent.run.trainer import train
from tests.conftest import (
    REPO_ROOT,
    TINY_RUN,
    agent_for,
    checkpoint_for,
    collector_for,
    compose_config,
    exploration_for,
    q_network_for,
    run_module,
)

BUDGET = 640  # TINY_RUN's collector.total_frames


def wandb_ids(run_dir: Path) -> list[str]:
    return sorted(p.name.rsplit("-", 1)[-1] for p in (run_dir / "wandb").glob("offline-run-*"))


def snapshot(run_dir: Path) -> dict[str, bytes]:
    """The run's own files: checkpoints, scalars, summary, wandb folders."""
    paths = [*(run_dir / "checkpoints").iterdir(), run_dir / "scalars.csv"]
    paths += [run_dir / "summary.json", *(run_dir / "wandb").glob("offline-run-*")]
    return {str(p): p.read_bytes() if p.is_file() else b"dir" for p in paths}


def test_resume_ends_at_the_budget_extends_to_a_new_one_and_refuses_the_rest(tmp_path):
    run_dir = tmp_path / "run"
    first = train(compose_config([*TINY_RUN, "logger=wandb"]), run_dir)
    assert first["frames"] == BUDGET and not (run_dir / LOCK_FILE).exists()
    before = snapshot(run_dir)

    finished = run_module("circle_agent.train", [f"resume={run_dir}"], REPO_ROOT)
    assert finished.returncode == 0, finished.stderr[-2000:]
    assert finished.stdout.strip().splitlines() == [
        f"run dir {run_dir} is finished: {BUDGET} frames of its {BUDGET}-frame budget; "
        "train it longer with collector.total_frames=N"
    ]
    assert snapshot(run_dir) == before  # nothing collected, nothing written

    refused = run_module("circle_agent.train", [f"resume={run_dir}", "optim.lr=0.1"], REPO_ROOT)
    assert refused.returncode == 2
    assert refused.stderr.strip().splitlines() == [
        "error: optim.lr=0.1: a resumed run keeps its own config; "
        "only collector.total_frames and train.stop_when can change beside resume="
    ]
    assert snapshot(run_dir) == before

    extended = run_module(
        "circle_agent.train", [f"resume={run_dir}", "collector.total_frames=960"], REPO_ROOT
    )
    assert extended.returncode == 0, extended.stderr[-2000:]
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["frames"] == 960 and summary["updates"] > first["updates"]
    newest = RunCheckpoints(run_dir).resume_candidates()[0]
    assert newest.name == f"step-{960:010d}.pt"
    assert read_config(newest).collector.total_frames == 960  # the run's budget now
    ids = wandb_ids(run_dir)
    assert len(ids) == 2 and len(set(ids)) == 1  # a second offline folder of the same run
    lines = extended.stdout.strip().splitlines()[-5:]  # the closing summary
    assert lines[0].startswith(f"run dir: {run_dir} (960 frames, ")
    assert lines[2] == f"best checkpoint: {run_dir / 'checkpoints' / 'best.pt'}"
    assert lines[3] == f"wandb (offline): wandb sync {run_dir / 'wandb'}/offline-run-*-{ids[0]}"
    assert lines[4] == f"report: python -m circle_agent.report {run_dir}"
    assert not (run_dir / LOCK_FILE).exists()


def test_only_budget_overrides_pass_beside_resume():
    keys = check_overrides(["resume=x", "collector.total_frames=9", "train.stop_when=never"])
    assert keys == ["collector.total_frames", "train.stop_when"]
    for override in ["collector=sync", "~collector.total_frames", "+extra=1", "seed=1"]:
        with pytest.raises(ResumeError, match=f"^{re.escape(override)}: a resumed run keeps"):
            check_overrides(["resume=x", override])


@pytest.mark.parametrize(
    ("overrides", "progress", "finished"),
    [
        (["train.stop_when=circling"], {"frames": 320, "first_success_frames": 256}, True),
        (["train.stop_when=never"], {"frames": 320, "first_success_frames": 256}, False),
        (["train.stop_when=circling"], {"frames": 320, "first_success_frames": None}, False),
        (["collector.total_frames=256"], {"frames": 320}, True),
    ],
)
def test_a_run_is_finished_at_its_budget_or_at_the_success_it_stops_on(
    overrides, progress, finished
):
    cfg = compose_config([*TINY_RUN, *overrides])
    OmegaConf.set_struct(cfg, False)
    line = Resume(cfg, Path("run"), Path("run/checkpoints/latest.pt"), progress).finished()
    assert (line is not None) == finished
    if finished:
        assert line.startswith("run dir run is finished: 320 frames")


def test_the_budget_overrides_land_on_the_saved_config(tmp_path):
    saved = compose_config([*TINY_RUN, "seed=5"])
    progress = {"frames": 320, "first_success_frames": None}
    agent, exploration = agent_for(saved), exploration_for(saved)
    path = tmp_path / "checkpoints" / f"step-{320:010d}.pt"
    checkpoint_for(agent, exploration, progress, saved).save(path)
    overrides = [f"resume={tmp_path}", "train.stop_when=circling", "collector.total_frames=960"]
    resume = prepare_resume(compose_config(overrides), overrides)
    assert resume.checkpoint == path and resume.frames == 320 and resume.finished() is None
    assert resume.cfg.seed == 5 and resume.cfg.env.num_robots == 16  # the run's own
    assert resume.cfg.collector.total_frames == 960
    assert resume.cfg.train.stop_when.name == "circling"


def test_collectors_get_whole_batches_and_never_an_endless_budget():
    cfg = compose_config([*TINY_RUN, "collector=sync", "collector.total_frames=100"])
    policy = make_exploration_policy(q_network_for(cfg), exploration_for(cfg))
    assert collected_frames(cfg.collector) == 128  # 4 batches of 32
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        collector = collector_for(cfg, policy)
    collector.shutdown()
    assert collector.total_frames == 128
    assert not [w for w in caught if "total_frames" in str(w.message)]
    for left in (0, -32):  # torchrl would collect for ever
        with pytest.raises(ValueError, match=f"total_frames={left}"):
            collector_for(cfg, policy, total_frames=left)
