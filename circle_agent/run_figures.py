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
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import torch
from omegaconf import DictConfig
from tensordict import TensorDictBase

from circle_agent.envs.factory import make_reward
from circle_agent.evaluate import Evaluation, save_evaluation_figure, save_video
from circle_agent.exploration import EPSILON_KEY
from circle_agent.plots import (
    plot_episode_returns,
    plot_epsilon_per_episode,
    plot_policy_map,
    plot_reward_profile,
)
from circle_agent.policy_maps import policy_map, policy_map_title

FIGURES_DIR = "figures"
EPISODES_CSV = "episodes.csv"
_COLUMNS = ["frames", "episode", "return", "length", "epsilon"]


class RunFigures:
    """Collects what the figures need during a run and draws them."""

    def __init__(self, cfg: DictConfig, run_dir: Path, resumed_frames: int | None = None):
        self.cfg = cfg
        self.directory = Path(run_dir) / FIGURES_DIR
        self.directory.mkdir(parents=True, exist_ok=True)
        self.csv = self.directory / EPISODES_CSV
        self.is_circle = cfg.env.name != "maze"
        self.video: Path | None = None
        self._maps_done = {k for k in cfg.figures.policy_map_episodes if resumed_frames}
        if resumed_frames is not None and self.csv.exists():
            # Episodes logged after the checkpoint are collected again: drop them.
            rows = [row for row in self._rows() if int(row["frames"]) <= resumed_frames]
            self._write(rows, mode="w")
            self._maps_done = {
                k
                for k in cfg.figures.policy_map_episodes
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
        if not self.is_circle:
            return {}
        drawn = {}
        for k in self.cfg.figures.policy_map_episodes:
            if k <= episodes_per_robot and k not in self._maps_done:
                self._maps_done.add(k)
                drawn[f"figures/policy_map_{k}"] = self._policy_map(
                    q_network, f"policy_map_{k}.png", f"after {k} episodes per robot"
                )
        return drawn

    def _policy_map(self, q_network, name: str, when: str) -> Path:
        figures, env = self.cfg.figures, self.cfg.env
        omega = policy_map(q_network, self.cfg, figures.policy_map_resolution, figures.extent)
        np.save((self.directory / name).with_suffix(".npy"), omega)  # for reports
        return plot_policy_map(
            omega,
            figures.extent,
            self.directory / name,
            radius=env.radius,
            title=policy_map_title(self.cfg, when),
            omega_range=(env.omega_min, env.omega_max),
        )

    def final(self, q_network, last_eval: Evaluation | None) -> dict[str, Path]:
        """All end-of-run figures; returns ``{wandb image name: path}``."""
        rows = self._rows()
        returns = np.array([float(row["return"]) for row in rows])
        drawn = {
            "figures/returns": plot_episode_returns(
                returns, self.directory / "returns.png", self.cfg.figures.returns_window
            ),
            "figures/epsilon": plot_epsilon_per_episode(
                np.array([int(row["episode"]) for row in rows]),
                np.array([float(row["epsilon"]) for row in rows]),
                self.directory / "epsilon.png",
            ),
        }
        if last_eval is not None and self.cfg.eval.video:
            self.video = save_video(last_eval, self.cfg, self.directory / "rollout.gif")
        if last_eval is not None:
            drawn["figures/trajectory"] = save_evaluation_figure(
                last_eval,
                self.directory / "trajectory.png",
                self.cfg,
                q_network,
                f"greedy rollout after training: {last_eval.metrics.label()}",
            )
        if self.is_circle:
            drawn["figures/reward_profile"] = self._reward_profile()
            drawn["figures/policy_map_final"] = self._policy_map(
                q_network, "policy_map_final.png", "after training"
            )
        return drawn

    def _reward_profile(self) -> Path:
        env = self.cfg.env
        distance = torch.linspace(0.0, env.arena_half_width, 1001, dtype=torch.float64)
        position = torch.stack([distance, torch.zeros_like(distance)], dim=-1)
        # Driving along the circle (for rewards that read the velocity).
        velocity = torch.stack(
            [torch.zeros_like(distance), torch.full_like(distance, env.linear_speed)], dim=-1
        )
        reward = make_reward(self.cfg)(position, velocity)
        title = f"reward={self.cfg.reward.kind} " + ", ".join(
            f"{k}={v}" for k, v in self.cfg.reward.items() if k != "kind"
        )
        return plot_reward_profile(
            distance.numpy(),
            reward.numpy(),
            self.directory / "reward_profile.png",
            radius=env.radius,
            title=title + " (driving along the circle)",
        )
