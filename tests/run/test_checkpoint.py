"""Checkpoints: round trip to a greedy policy, and clear errors for bad files."""

from __future__ import annotations

import pytest
import torch
from tensordict import TensorDict

from circle_agent import load_policy
from circle_agent.run.checkpoint import BEST, CHECKPOINT_DIR, CheckpointLoadError
from circle_agent.run.checkpoint_reader import read_config
from tests.conftest import agent_for, checkpoint_for, compose_config, env_for, exploration_for


@pytest.fixture
def saved(tmp_path):
    cfg = compose_config(["env.n_actions=11", "network.num_cells=[32,32]"])
    agent = agent_for(cfg)
    counters = {"frames": 1234}
    path = tmp_path / CHECKPOINT_DIR / BEST
    checkpoint_for(agent, exploration_for(cfg), counters, cfg).save(path)
    return cfg, agent, tmp_path, path


def test_load_policy_restores_the_greedy_policy(saved):
    _, agent, run_dir, _ = saved
    policy, loaded_cfg = load_policy(run_dir)  # a run dir means its best.pt
    assert loaded_cfg.env.n_actions == 11 and list(loaded_cfg.network.num_cells) == [32, 32]
    obs = TensorDict({"observation": torch.randn(50, 4)}, batch_size=[50])
    assert torch.equal(policy(obs.clone())["action"], agent.q_network(obs.clone())["action"])
    rollout = env_for(loaded_cfg).rollout(20, policy)  # acts on env_for(cfg)
    assert rollout.shape == (loaded_cfg.env.num_robots, 20)


def test_config_is_stored_resolved(saved):
    *_, path = saved
    assert read_config(path).env.n_actions == 11


def test_missing_and_corrupt_checkpoints_raise_one_line_errors(saved, tmp_path):
    _, _, _, path = saved
    with pytest.raises(CheckpointLoadError, match="no such checkpoint"):
        load_policy(tmp_path / "nope.pt")
    empty_dir = tmp_path / "empty"
    empty_dir.mkdir()
    with pytest.raises(CheckpointLoadError, match="holds no"):
        load_policy(empty_dir)
    corrupt = tmp_path / "corrupt.pt"
    corrupt.write_bytes(path.read_bytes()[:200])
    with pytest.raises(CheckpointLoadError, match="not a readable checkpoint") as info:
        load_policy(corrupt)
    assert "\n" not in str(info.value)
    text = tmp_path / "text.pt"
    text.write_text("hello")
    with pytest.raises(CheckpointLoadError):
        load_policy(text)


def test_best_stays_the_best_evaluations_weights_when_latest_moves_on(tmp_path):
    """best.pt is kept from latest.pt's file; the next save of latest.pt leaves it alone."""
    from circle_agent.run.checkpoint import LATEST, RunCheckpoints

    cfg = compose_config(["network.num_cells=[16]"])
    agent = agent_for(cfg)
    checkpoint = checkpoint_for(agent, exploration_for(cfg), {"frames": 1}, cfg)
    checkpoints = RunCheckpoints(tmp_path)
    best = checkpoints.keep_as(checkpoints.save(checkpoint, LATEST, 1), BEST)
    kept = best.read_bytes()
    with torch.no_grad():
        for parameter in agent.q_network.parameters():
            parameter.add_(1.0)
    checkpoints.save(checkpoint, LATEST, 2)
    assert best.read_bytes() == kept != (tmp_path / CHECKPOINT_DIR / LATEST).read_bytes()
    weight = next(load_policy(best)[0].parameters())
    assert torch.equal(weight + 1.0, next(agent.q_network.parameters()))
    assert not list((tmp_path / CHECKPOINT_DIR).glob(".*.tmp"))


def test_checkpoint_latest_is_the_newest_runs_best(tmp_path, monkeypatch):
    import os

    from circle_agent.run.checkpoint import LATEST, resolve_checkpoint

    monkeypatch.chdir(tmp_path)
    with pytest.raises(CheckpointLoadError, match="checkpoint=latest: no run"):
        resolve_checkpoint("latest")
    for age, name in ((100, "2026-12-20/09-00-00"), (10, "2026-12-19/23-00-00"),
                      (50, "multirun/2026-12-20/10-00-00/3")):
        folder = tmp_path / "outputs" / name / CHECKPOINT_DIR
        folder.mkdir(parents=True)
        for file in (BEST, LATEST):
            (folder / file).write_bytes(b"x")
            os.utime(folder / file, (1e9 - age, 1e9 - age))
    newest = tmp_path / "outputs" / "2026-12-19/23-00-00" / CHECKPOINT_DIR / BEST
    assert resolve_checkpoint("latest").resolve() == newest.resolve()


def test_every_console_script_names_a_main():
    import importlib
    import tomllib

    from tests.conftest import REPO_ROOT

    scripts = tomllib.loads((REPO_ROOT / "pyproject.toml").read_text())["project"]["scripts"]
    assert {"circle-agent-report", "circle-agent-study"} <= set(scripts)
    for target in scripts.values():
        module, function = target.split(":")
        assert callable(getattr(importlib.import_module(module), function)), target
