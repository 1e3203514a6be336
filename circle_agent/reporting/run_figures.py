"""The report's figures for every run, saved under ``<run dir>/figures/``.

* ``reward_profile.png`` (Fig. 3): the configured reward against the distance;
* ``epsilon.png`` (Fig. 4): the epsilon each finished episode was explored with;
* ``returns.png`` (Figs. 5a, 7a): return per finished episode, moving average;
* ``trajectory.png`` (Figs. 5b, 7b): the last greedy evaluation rollout;
* ``policy_map_<k>.png`` (Figs. 6, 8): the greedy omega over positions once
  every robot has finished ``k`` episodes (``figures.policy_map_episodes``),
  and ``policy_map_final.png``; each map's values also as ``.npy``.

The finished episodes are also kept as ``figures/episodes.csv`` (frames,
episode index, return, length, epsilon), appended as the run goes.
Matplotlib is imported when a figure is drawn, not when a run starts.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from omegaconf import DictConfig

from circle_agent.common.options import require
from circle_agent.dqn.keys import EPSILON_KEY

if TYPE_CHECKING:
    from tensordict import TensorDictBase

    from circle_agent.tasks.base import Task
    from circle_agent.tasks.evaluation import Evaluation

FIGURES_DIR = "figures"
EPISODES_CSV = "episodes.csv"
_COLUMNS = ["frames", "episode", "return", "length", "epsilon"]


@dataclass
class FiguresConfig:
    """The report's figures in ``<run dir>/figures/`` (:class:`RunFigures`)."""

    policy_map_episodes: list[int] = field(default_factory=lambda: [1, 10, 100])
    policy_map_resolution: int = 41
    extent: float = 6.0
    returns_window: int = 20


def check_figures(fig: DictConfig) -> None:
    require(
        fig.policy_map_resolution >= 2,
        "figures.policy_map_resolution",
        ">= 2",
        fig.policy_map_resolution,
    )
    require(fig.extent > 0, "figures.extent", "> 0", fig.extent)
    require(fig.returns_window >= 1, "figures.returns_window", ">= 1", fig.returns_window)


class RunFigures:
    """Collects what the figures need during a run and draws them."""

    def __init__(
        self,
        task: Task,
        figures: DictConfig,
        run_dir: Path,
        resumed_frames: int | None = None,
    ):
        self.task, self.figures = task, figures
        self.directory = Path(run_dir) / FIGURES_DIR
        self.directory.mkdir(parents=True, exist_ok=True)
        self.csv = self.directory / EPISODES_CSV
        self.video: Path | None = None
        self._maps_done = {k for k in figures.policy_map_episodes if resumed_frames}
        if resumed_frames is not None and self.csv.exists():
            # Episodes logged after the checkpoint are collected again: drop them.
            rows = [row for row in self._rows() if int(row["frames"]) <= resumed_frames]
            self._write(rows, mode="w")
            self._maps_done = {
                k
                for k in figures.policy_map_episodes
                if (self.directory / f"policy_map_{k}.png").exists()
            }
        elif not self.csv.exists():
            self._write([], mode="w")

    def _rows(self) -> list[dict[str, str]]:
        with self.csv.open() as file:
            return list(csv.DictReader(file))

    def _write(self, rows: list[dict], mode: str) -> None:
        with self.csv.open(mode, newline="") as file:
            writer = csv.DictWriter(file, fieldnames=_COLUMNS)
            if mode == "w":
                writer.writeheader()
            writer.writerows(rows)

    def record(self, data: TensorDictBase, frames: int, epsilon: float) -> None:
        """Append the episodes that finished in a collected batch."""
        done = data["next", "done"].squeeze(-1)
        if not done.any():
            return
        eps = data.get(EPSILON_KEY, None)
        applied = eps[done].squeeze(-1).tolist() if eps is not None else None
        returns = data["next", "episode_reward"][done].squeeze(-1).tolist()
        lengths = data["next", "step_count"][done].squeeze(-1).tolist()
        episodes = data["episode"][done].squeeze(-1).tolist()
        rows = [
            {
                "frames": frames,
                "episode": e,
                "return": f"{r:.6g}",
                "length": n,
                "epsilon": f"{applied[i] if applied is not None else epsilon:.6g}",
            }
            for i, (e, r, n) in enumerate(zip(episodes, returns, lengths, strict=True))
        ]
        self._write(rows, mode="a")

    def policy_maps_due(self, q_network, episodes_per_robot: int) -> dict[str, Path]:
        """Policy maps for the thresholds that every robot has now passed."""
        drawn = {}
        for k in self.figures.policy_map_episodes:
            if k <= episodes_per_robot and k not in self._maps_done:
                self._maps_done.add(k)
                picture = self._policy_map(
                    q_network, f"policy_map_{k}.png", f"after {k} episodes per robot"
                )
                if picture is not None:
                    drawn[f"figures/policy_map_{k}"] = picture
        return drawn

    def _policy_map(self, q_network, name: str, when: str) -> Path | None:
        """The map of the task's greedy action values; ``None`` for a task without one."""
        from circle_agent.common.plots import plot_policy_map
        from circle_agent.reporting.policy_maps import policy_map

        figures = self.figures
        drawn = policy_map(q_network, self.task, figures.policy_map_resolution, figures.extent)
        if drawn is None:
            return None
        values, note = drawn
        np.save((self.directory / name).with_suffix(".npy"), values)  # for reports
        grid = self.task.action_values
        return plot_policy_map(
            values,
            figures.extent,
            self.directory / name,
            radius=self.task.env_cfg.radius,
            title=f"greedy omega {when}{note}",
            omega_range=(float(grid[0]), float(grid[-1])),
        )

    def held_out(self, evaluations: dict[str, Evaluation]) -> dict[str, Path]:
        """The held-out goals' evaluations in one picture (``held_out.png``), if any."""
        if not evaluations:
            return {}
        picture = self.task.held_out_figure(evaluations, self.directory / "held_out.png")
        return {} if picture is None else {"figures/held_out": picture}

    def final(self, q_network, last_eval: Evaluation | None) -> dict[str, Path]:
        """All end-of-run figures; returns ``{wandb image name: path}``."""
        from circle_agent.common.plots import (
            plot_episode_returns,
            plot_epsilon_per_episode,
            plot_reward_profile,
        )

        rows = self._rows()
        returns = np.array([float(row["return"]) for row in rows])
        drawn = {
            "figures/returns": plot_episode_returns(
                returns, self.directory / "returns.png", self.figures.returns_window
            ),
            "figures/epsilon": plot_epsilon_per_episode(
                np.array([int(row["episode"]) for row in rows]),
                np.array([float(row["epsilon"]) for row in rows]),
                self.directory / "epsilon.png",
            ),
        }
        task = self.task
        if last_eval is not None and task.eval_cfg.video:
            path = self.directory / "rollout.gif"
            self.video = task.save_video(last_eval, path)
        if last_eval is not None:
            drawn["figures/trajectory"] = task.evaluation_figure(
                last_eval,
                self.directory / "trajectory.png",
                q_network,
                f"greedy rollout after training: {last_eval.metrics.label()}",
            )
        profile = task.reward_profile()
        if profile is not None:
            distance, reward, title = profile
            drawn["figures/reward_profile"] = plot_reward_profile(
                distance.numpy(),
                reward.numpy(),
                self.directory / "reward_profile.png",
                radius=task.env_cfg.radius,
                title=title,
            )
        final_map = self._policy_map(q_network, "policy_map_final.png", "after training")
        if final_map is not None:
            drawn["figures/policy_map_final"] = final_map
        return drawn
