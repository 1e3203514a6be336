"""Train DQN to drive the TurtleBot around the circle: ``python -m circle_agent.train``.

Hydra composes the config from ``conf/`` (any ``group=option`` or
``key=value`` override, ``-m`` for sweeps); the run writes into its Hydra run
dir: the offline wandb run (or CSV logs), ``checkpoints/latest.pt`` and
``checkpoints/best.pt`` with the trajectory PNG of each, and ``summary.json``.

The loop: collect a batch with the epsilon-greedy policy, store its
transitions, take ``optim.updates_per_batch`` gradient steps on replayed
batches, evaluate greedily every ``eval.interval`` frames, log, checkpoint.
"""

from __future__ import annotations

import json
import random
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import hydra
import numpy as np
import torch
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig
from tensordict import TensorDictBase
from tqdm import tqdm

from circle_agent.agent import make_agent
from circle_agent.checkpoint import BEST, CHECKPOINT_DIR, LATEST, training_checkpoint
from circle_agent.collector import make_collector
from circle_agent.config import CONF_DIR, ConfigError, validate
from circle_agent.evaluate import (
    Evaluation,
    EvaluationHistory,
    evaluate,
    make_eval_env,
    save_evaluation_figure,
)
from circle_agent.exploration import make_exploration, make_exploration_policy
from circle_agent.loggers import close_logger, make_logger
from circle_agent.replay_buffer import make_replay_buffer, transitions, update_priorities

LOG_INTERVAL_FRAMES = 1_000
"""Training scalars are averaged and logged about this often."""


def seed_everything(seed: int) -> None:
    random.seed(seed)
    np.random.seed(seed)
    torch.manual_seed(seed)


@dataclass
class Counters:
    """Progress of a run; saved in every checkpoint."""

    frames: int = 0
    updates: int = 0
    episodes: int = 0
    evaluations: int = 0
    wall_time_s: float = 0.0
    first_success_frames: int | None = None
    first_success_wall_time_s: float | None = None
    history: dict[str, Any] = field(default_factory=dict)


class TrainingStats:
    """Running means of the training scalars between two log lines."""

    def __init__(self) -> None:
        self._sums: dict[str, float] = {}
        self._counts: dict[str, int] = {}
        self.last: dict[str, float] = {}

    def add(self, name: str, values: torch.Tensor) -> None:
        values = values.detach().float().reshape(-1)
        if values.numel():
            self._sums[name] = self._sums.get(name, 0.0) + float(values.sum())
            self._counts[name] = self._counts.get(name, 0) + values.numel()

    def pop_means(self) -> dict[str, float]:
        means = {name: total / self._counts[name] for name, total in self._sums.items()}
        self.last.update(means)
        self._sums.clear()
        self._counts.clear()
        return means


def record_batch(stats: TrainingStats, data: TensorDictBase) -> int:
    """Add a collected batch's episode and Q statistics; return the finished episodes."""
    done = data["next", "done"]
    stats.add("train/episode_return", data["next", "episode_reward"][done])
    stats.add("train/episode_length", data["next", "step_count"][done])
    if "chosen_action_value" in data:
        stats.add("train/q_value", data["chosen_action_value"])
    return int(done.sum())


def eval_metrics(evaluation: Evaluation, history: EvaluationHistory) -> dict[str, float]:
    """Scalars of an evaluation, with the success rate as ``eval/<success>_rate``
    (``eval/circling_rate`` for the TurtleBot)."""
    metrics = {f"eval/{key}": float(value) for key, value in evaluation.as_dict().items()}
    metrics[f"eval/{evaluation.metrics.SUCCESS}_rate"] = history.success_rate
    return metrics


def save_evaluation(
    run_dir: Path, name: str, evaluation: Evaluation, cfg: DictConfig, policy, frames: int
) -> Path:
    """The picture of an evaluation, ``<checkpoint>_trajectory.png`` beside the checkpoint."""
    path = run_dir / CHECKPOINT_DIR / f"{Path(name).stem}_trajectory.png"
    title = f"{frames} frames: {evaluation.metrics.label()}"
    return save_evaluation_figure(evaluation, path, cfg, policy, title)


def train(cfg: DictConfig, run_dir: Path, run_name: str = "circle_agent") -> dict[str, Any]:
    """Run one training job into ``run_dir``; returns the summary (also ``summary.json``)."""
    torch.set_num_threads(cfg.train.num_threads)
    seed_everything(cfg.seed)
    agent = make_agent(cfg)
    exploration = make_exploration(cfg)
    policy = make_exploration_policy(agent.q_network, exploration)
    buffer = make_replay_buffer(cfg.replay_buffer)
    prioritized = cfg.replay_buffer.kind == "prioritized"
    collector = make_collector(cfg, policy)
    eval_env = make_eval_env(cfg)
    logger = make_logger(cfg, run_dir, run_name)

    counters = Counters()
    counter_state: dict[str, Any] = {}
    checkpoint = training_checkpoint(agent, exploration, counter_state, cfg)
    history = EvaluationHistory()
    stats = TrainingStats()
    last_eval: Evaluation | None = None
    next_eval = cfg.eval.interval
    next_log = LOG_INTERVAL_FRAMES
    start = time.perf_counter()
    progress = tqdm(
        total=cfg.collector.total_frames,
        disable=not cfg.train.progress_bar,
        unit="frame",
        dynamic_ncols=True,
    )

    def run_evaluation() -> Evaluation:
        evaluation = evaluate(agent.q_network, eval_env, cfg)
        counters.evaluations += 1
        counters.wall_time_s = time.perf_counter() - start
        if evaluation.success and counters.first_success_frames is None:
            counters.first_success_frames = counters.frames
            counters.first_success_wall_time_s = counters.wall_time_s
        is_best = history.add(evaluation)
        counters.history = history.state_dict()
        counter_state.clear()
        counter_state.update(vars(counters))
        names = [LATEST, BEST] if is_best else [LATEST]
        for name in names:
            checkpoint.save(run_dir / CHECKPOINT_DIR / name, metadata={"frames": counters.frames})
            save_evaluation(run_dir, name, evaluation, cfg, agent.q_network, counters.frames)
        return evaluation

    try:
        for data in collector:
            frames = data.numel()
            counters.frames += frames
            counters.episodes += record_batch(stats, data)
            buffer.extend(transitions(data))
            exploration.step(frames)

            if counters.frames >= cfg.collector.init_random_frames:
                for _ in range(cfg.optim.updates_per_batch):
                    batch = buffer.sample()
                    stats.add("train/q_loss", agent.update(batch))
                    if prioritized:
                        update_priorities(buffer, batch)
                    counters.updates += 1
            if cfg.collector.kind == "multi":
                collector.update_policy_weights_()

            metrics: dict[str, float] = {}
            final = counters.frames >= cfg.collector.total_frames
            if counters.frames >= next_eval or final:
                next_eval += cfg.eval.interval * (
                    1 + (counters.frames - next_eval) // cfg.eval.interval
                )
                last_eval = run_evaluation()
                metrics.update(eval_metrics(last_eval, history))
            elapsed = time.perf_counter() - start
            counters.wall_time_s = elapsed
            if counters.frames >= next_log or metrics or final:
                next_log = counters.frames + LOG_INTERVAL_FRAMES
                metrics.update(stats.pop_means())
                metrics["train/epsilon"] = float(exploration.eps)
                metrics["train/updates"] = counters.updates
                metrics["train/episodes"] = counters.episodes
                metrics["time/fps"] = counters.frames / elapsed
                metrics["time/elapsed_s"] = elapsed
                if logger is not None:
                    logger.log_metrics(metrics, step=counters.frames)
            progress.update(frames)
            progress.set_postfix(
                fps=f"{counters.frames / elapsed:.0f}",
                eps=f"{float(exploration.eps):.2f}",
                ret=f"{stats.last.get('train/episode_return', float('nan')):.1f}",
                eval=_eval_label(last_eval),
                refresh=False,
            )
            if cfg.train.stop_when.name != "never" and last_eval and last_eval.success:
                break
    finally:
        progress.close()
        collector.shutdown()
        eval_env.close()
        close_logger(logger)

    # Task words in the summary: "first_circling_frames" for the TurtleBot.
    success = last_eval.metrics.SUCCESS if last_eval else "success"
    summary = {
        key.replace("success", success): value
        for key, value in vars(counters).items()
        if key != "history"
    }
    summary[f"{success}_rate"] = history.success_rate
    summary["final_eval"] = last_eval.as_dict() if last_eval else None
    summary["final_score"] = last_eval.metrics.score if last_eval else None
    (run_dir / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    return summary


def _eval_label(evaluation: Evaluation | None) -> str:
    return "-" if evaluation is None else evaluation.metrics.label()


@hydra.main(version_base=None, config_path=str(CONF_DIR), config_name="config")
def main(cfg: DictConfig) -> float | None:
    """Hydra entry point; returns the final evaluation's score (higher is better, for sweepers)."""
    try:
        validate(cfg)
    except ConfigError as error:
        print(f"error: {error}", file=sys.stderr)
        raise SystemExit(2) from None
    hydra_cfg = HydraConfig.get()
    run_dir = Path(hydra_cfg.runtime.output_dir)
    run_name = hydra_cfg.job.override_dirname or "default"
    summary = train(cfg, run_dir, run_name)
    return summary["final_score"]


if __name__ == "__main__":
    main()
