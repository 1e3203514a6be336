"""Rows 6 and 8: the training loop itself, and greedy evaluations."""

from __future__ import annotations

import tempfile
from collections.abc import Callable
from pathlib import Path

from hydra import compose, initialize_config_dir
from omegaconf import DictConfig

from circle_agent.dqn.network import make_constant_q_network, q_value_net
from circle_agent.run.build import build_learner
from circle_agent.run.config import CONF_DIR
from circle_agent.run.trainer import train
from circle_agent.tasks.registry import make_task


def evaluation_rate(cfg: DictConfig, rollout: str) -> Callable[[], int]:
    """Steps per second of greedy evaluations (``eval.rollout``), a circling policy."""
    eval_cfg = cfg.copy()
    eval_cfg.eval.rollout = rollout
    task = make_task(eval_cfg)
    evaluator = task.make_evaluator()
    # Always the omega closest to 0.1 rad/s: the robot circles, never leaves the arena.
    action = int((task.action_values - 0.1).abs().argmin())
    network = make_constant_q_network(build_learner(eval_cfg, task).agent.q_network, action)

    def run() -> int:
        return len(evaluator(network, q_value_net(network)).trajectory) - 1

    return run


def training_rate(cfg: DictConfig, frames: int) -> Callable[[], tuple[int, float]]:
    """Frames and seconds of the training loop (the run's start-up not counted)."""
    run_cfg = cfg.copy()
    run_cfg.collector.total_frames = frames
    run_cfg.eval.interval = frames * 10  # only the final evaluation
    run_cfg.eval.steps = 1 + run_cfg.eval.window_start
    run_cfg.logger = compose_default(["logger=none"]).logger
    run_cfg.train.progress_bar = False

    def run() -> tuple[int, float]:
        with tempfile.TemporaryDirectory() as run_dir:
            summary = train(run_cfg, Path(run_dir))
        return summary["frames"], summary["wall_time_s"] - summary["startup_s"]

    return run


def compose_default(overrides: list[str]) -> DictConfig:
    with initialize_config_dir(str(CONF_DIR), version_base=None):
        return compose("config", overrides=overrides)
