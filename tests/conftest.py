"""Shared fixtures: configs composed from the real ``conf/``, and CLI runners."""

from __future__ import annotations

import inspect
import os
import re
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import pytest
from hydra import compose, initialize_config_dir
from omegaconf import DictConfig

from circle_agent.run.config import CONF_DIR

REPO_ROOT = Path(__file__).resolve().parent.parent

TINY_RUN = [
    "collector.total_frames=640",
    "collector.frames_per_batch=32",
    "collector.init_random_frames=320",
    "eval.interval=320",
    "eval.steps=60",
    "eval.window_start=20",
    "env.max_steps=30",
    "env.num_robots=16",
    "replay_buffer.batch_size=32",
    "optim.updates_per_batch=2",
    "train.progress_bar=false",
]
"""Overrides that shrink a training run to a few seconds."""


STARTS_A_PROCESS_OR_A_RUN = re.compile(
    r"(?<![\w.])(run_module|run_study|start_training|train|Trainer)\(|subprocess\.(run|Popen)\("
)
"""Calls that make a test slow: a command in a subprocess, a training run."""


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """Mark ``slow`` every test that starts a process or a training run, itself or in
    a fixture it uses, so that ``pytest -m "not slow"`` stays a quick loop of the
    in-process tests; CI (``.ci/run``) runs them all."""
    for item in items:
        function = getattr(item, "function", None)
        if function is None or item.get_closest_marker("slow"):
            continue
        sources = [function]
        for definitions in item._fixtureinfo.name2fixturedefs.values():
            sources += [definition.func for definition in definitions]
        for source in sources:
            try:
                text = inspect.getsource(source)
            except (OSError, TypeError):
                continue
            if STARTS_A_PROCESS_OR_A_RUN.search(text):
                item.add_marker(pytest.mark.slow)
                break


ONE_ROBOT_FROM_THE_ORIGIN = ["env.num_robots=1", "env.random_heading=false", "env.start_radius=0"]
"""The report's episode start: one robot (``DMControlWrapper``) at the origin facing +x."""


def compose_config(overrides: list[str] | None = None) -> DictConfig:
    """The config ``python -m circle_agent.train`` would see for these overrides."""
    with initialize_config_dir(str(CONF_DIR), version_base=None):
        return compose("config", overrides=overrides or [])


# Components built from a whole config, as a run builds them (``run/trainer.py``).


def task_for(cfg: DictConfig):
    from circle_agent.tasks.registry import make_task

    return make_task(cfg)


def env_for(cfg: DictConfig, **kwargs):
    """The task's training env (``evaluation=``, ``max_steps=``, ``seed=`` as the task takes)."""
    return task_for(cfg).make_env(**kwargs)


def q_network_for(cfg: DictConfig):
    from circle_agent.dqn.network import make_q_network

    task = task_for(cfg)
    return make_q_network(cfg.network, task.observation_size, task.n_actions, task.position_frames)


def constant_q_network_for(cfg: DictConfig, action: int):
    from circle_agent.dqn.network import make_constant_q_network

    return make_constant_q_network(q_network_for(cfg), action)


def agent_for(cfg: DictConfig):
    from circle_agent.run.build import build_learner

    return build_learner(cfg, task_for(cfg)).agent


def exploration_for(cfg: DictConfig):
    from circle_agent.dqn.exploration import make_exploration

    task = task_for(cfg)
    return make_exploration(cfg.exploration, task.n_actions, task.action_values, seed=cfg.seed)


def collector_for(cfg: DictConfig, policy, **kwargs):
    from circle_agent.dqn.collector import make_collector

    return make_collector(cfg.collector, task_for(cfg).make_env, policy, cfg.seed, **kwargs)


def checkpoint_for(agent, exploration, progress: dict, cfg: DictConfig, replay_buffer=None):
    from circle_agent.run.checkpoint import training_checkpoint
    from circle_agent.run.config import to_container

    return training_checkpoint(agent, exploration, progress, to_container(cfg), replay_buffer)


@pytest.fixture
def make_cfg() -> Callable[..., DictConfig]:
    return compose_config


def command_env(extra: dict[str, str] | None = None) -> dict[str, str]:
    """The environment of a command a test starts, as a user's shell would give it.

    wandb keeps the address of this process's wandb service in ``WANDB_SERVICE`` after
    an in-process run of a test, and a command that inherits it logs through that
    service: a run killed with SIGKILL then stays open there, and its resume is refused
    ("run ID ... is in use"). A command started here gets a service of its own.
    """
    env = {
        **os.environ,
        "RL_WARNINGS": "False",
        "WANDB_MODE": "offline",
        "WANDB_SILENT": "true",
        **(extra or {}),
    }
    env.pop("WANDB_SERVICE", None)
    return env


def run_module(
    module: str,
    args: list[str],
    cwd: Path,
    timeout: float = 300,
    env: dict[str, str] | None = None,
) -> subprocess.CompletedProcess:
    """Run ``python -m module args`` as a user would, from ``cwd`` (``env`` adds variables)."""
    return subprocess.run(
        [sys.executable, "-m", module, *args],
        cwd=cwd,
        env=command_env(env),
        capture_output=True,
        text=True,
        timeout=timeout,
    )


def acts_with_the_learners_weights(collector_overrides: list[str]) -> bool:
    """Whether a collector's first batch, after the learner changed its network and
    annealed epsilon to 0, holds the learner's greedy actions (the weights reached
    the collector's workers). The collector pushes weights itself or is asked to."""
    import torch
    from torchrl.envs import ExplorationType, set_exploration_type

    from circle_agent.dqn.egreedy_policy import make_exploration_policy

    cfg = compose_config(
        [
            *collector_overrides,
            "collector.frames_per_batch=64",
            "collector.total_frames=640",
            "collector.init_random_frames=0",
            "exploration.eps_end=0.0",
            "exploration.annealing_frames=64",
        ]
    )
    q_network = q_network_for(cfg)
    exploration = exploration_for(cfg)
    collector = collector_for(cfg, make_exploration_policy(q_network, exploration))
    try:
        with torch.no_grad():  # a network unlike the one the workers were built with
            for parameter in q_network.parameters():
                parameter.normal_()
        exploration.step(64)  # epsilon 1 -> 0
        if cfg.collector.kind != "async":  # async pushes the weights before each batch
            collector.update_policy_weights_()
        data = next(iter(collector))
    finally:
        collector.shutdown()
    assert data.numel() == 64
    with set_exploration_type(ExplorationType.DETERMINISTIC):
        greedy = q_network(data.select("observation").clone())["action"]
    return torch.equal(data["action"], greedy)
