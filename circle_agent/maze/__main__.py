"""``python -m circle_agent.maze maze=1d iterations=N [maze.targets=[[x,y],...]]``.

Runs the talk's tabular learner on the chosen maze, saves the Q-table and
V heatmaps into the Hydra run dir (and logs them with ``logger=wandb``), and
prints the final table as the last stdout line:
``{"actions": [...], "states": [...], "Q": [[...], ...]}`` (rows = actions).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig

from circle_agent.maze.config import register
from circle_agent.maze.pictures import plot_state_values
from circle_agent.maze.tabular import learn_q_table
from circle_agent.run.cli import hydra_entry_point, run_by_name, task_started
from circle_agent.run.config import CONF_DIR, to_container
from circle_agent.run.loggers import close_logger, log_images, make_logger
from circle_agent.tasks.maze.layouts import make_layout
from circle_agent.tasks.maze.pictures import plot_q_table

register()


@hydra.main(version_base=None, config_path=str(CONF_DIR), config_name="maze")
def hydra_main(cfg: DictConfig) -> None:
    task_started()
    try:
        layout = make_layout(cfg.maze.layout, cfg.maze.targets)
        if cfg.iterations < 1:
            raise ValueError(f"iterations must be >= 1 (got {cfg.iterations})")
        if not 0 <= cfg.gamma < 1:
            raise ValueError(f"gamma must be in [0, 1) (got {cfg.gamma})")
    except ValueError as error:
        print(f"error: {error}", file=sys.stderr)
        raise SystemExit(2) from None
    run_dir = Path(HydraConfig.get().runtime.output_dir)
    q = learn_q_table(layout, cfg.iterations, cfg.gamma, cfg.seed)
    images = {"maze/q_table": plot_q_table(layout, q, run_dir / "q_table.png")}
    if layout.height > 1:
        images["maze/values"] = plot_state_values(layout, q, run_dir / "state_values.png")
    logger = make_logger(cfg.logger, run_dir, f"maze-{layout.name}", config=to_container(cfg))
    log_images(logger, images)
    close_logger(logger)
    table = {
        "actions": layout.action_names,
        "states": list(range(layout.n_states)),
        "Q": [[round(float(v), 6) for v in row] for row in q],
    }
    (run_dir / "q_table.json").write_text(json.dumps(table) + "\n")
    print(json.dumps(table))


main = hydra_entry_point(hydra_main)
"""The console entry point: Hydra's start-up errors become one line (exit 2)."""


if __name__ == "__main__":
    run_by_name("circle_agent.maze.__main__")  # launchers pickle the task by reference
