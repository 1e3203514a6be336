"""``python -m circle_agent.noise [key=value ...]``: draw the noise pictures into the run dir.

Writes ``noise_1d.png`` (noise beside uniform random values),
``noise_2d.png`` (a field), ``ants.png`` and ``ants.gif`` (200 ants steered by
the noise) and logs the images to the run's logger (``logger=wandb`` for an
offline wandb run).
"""

from __future__ import annotations

import sys
from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig

from circle_agent.common.options import ConfigError
from circle_agent.noise import pictures
from circle_agent.noise.config import check_noise, register
from circle_agent.run.cli import hydra_entry_point, run_by_name, task_started
from circle_agent.run.config import CONF_DIR, to_container
from circle_agent.run.loggers import close_logger, log_images, make_logger

register()


@hydra.main(version_base=None, config_path=str(CONF_DIR), config_name="noise")
def hydra_main(cfg: DictConfig) -> None:
    task_started()
    run_dir = Path(HydraConfig.get().runtime.output_dir)
    ants = cfg.ants
    try:
        check_noise(cfg)
    except ConfigError as error:
        print(f"error: {error}", file=sys.stderr)
        raise SystemExit(2) from None
    paths = pictures.ant_paths(
        cfg.seed, ants.count, ants.steps, ants.frequency, ants.step_size, ants.time_scale
    )
    images = {
        "noise/1d": pictures.plot_noise_vs_random(cfg.seed, run_dir / "noise_1d.png", cfg.octaves),
        "noise/2d": pictures.plot_noise_field(cfg.seed, run_dir / "noise_2d.png", cfg.octaves),
        "noise/ants": pictures.plot_ants(paths, run_dir / "ants.png"),
    }
    if ants.gif:
        pictures.animate_ants(paths, run_dir / "ants.gif")
    logger = make_logger(cfg.logger, run_dir, "noise", config=to_container(cfg))
    log_images(logger, images)
    close_logger(logger)
    for path in images.values():
        print(path)


main = hydra_entry_point(hydra_main)
"""The console entry point: Hydra's start-up errors become one line (exit 2)."""


if __name__ == "__main__":
    run_by_name("circle_agent.noise.__main__")  # launchers pickle the task by reference
