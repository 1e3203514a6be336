"""Values a library would refuse (NumPy, torch, MuJoCo) stop the run first: one line
naming the key, exit code 2 (the evaluate CLI in-process, one bad value per key)."""

from __future__ import annotations

import pytest

from circle_agent.run.checkpoint import BEST, CHECKPOINT_DIR
from circle_agent.run.evaluate_cli import main as evaluate
from tests.conftest import agent_for, checkpoint_for, compose_config, exploration_for

BAD_VALUES = [
    ("seed=-1", "seed"),  # NumPy's seed is unsigned 32-bit
    ("seed=4294967296", "seed"),
    ("env.linear_speed=inf", "env.linear_speed"),
    ("env.omega_max=nan", "env.omega_max"),
    ("env.omega_min=2.0", "env.omega_min"),  # above omega_max
    ("env.n_actions=1", "env.n_actions"),
    ("env.physics_timestep=0", "env.physics_timestep"),
    ("env.control_timestep=0.015", "env.control_timestep"),  # not a multiple of 0.01
    ("env.control_timestep=inf", "env.control_timestep"),
    ("env.num_robots=0", "env.num_robots"),
    ("env.position_scale=inf", "env.position_scale"),
    ("reward.cap=inf", "reward.cap"),
    ("network.num_cells=[100,0]", "network.num_cells[1]"),
    ("loss.gamma=1.5", "loss.gamma"),
    ("exploration.eps_end=1.5", "exploration.eps_end"),
    ("optim.lr=nan", "optim.lr"),
    ("optim.max_grad_norm=inf", "optim.max_grad_norm"),
    ("optim.lr_end=0", "optim.lr_end"),
    ("optim.lr_decay_frames=0", "optim.lr_decay_frames"),
    ("optim.ema=1.5", "optim.ema"),
    ("goal.held_out_margin=-1", "goal.held_out_margin"),
    ("replay_buffer.batch_size=0", "replay_buffer.batch_size"),
    ("collector.frames_per_batch=0", "collector.frames_per_batch"),
    ("eval.steps=0", "eval.steps"),
    ("eval.circling_min_laps=-1", "eval.circling_min_laps"),
    ("eval.circling_max_radius_error=inf", "eval.circling_max_radius_error"),
    ("eval.video_every=0", "eval.video_every"),
    ("eval.overlap_frames=0", "eval.overlap_frames"),
    ("eval.video_width=0", "eval.video_width"),
    ("eval.video_height=4000", "eval.video_height"),  # beyond MuJoCo's offscreen buffer
    ("figures.extent=inf", "figures.extent"),
    ("train.num_threads=0", "train.num_threads"),
]


@pytest.fixture(scope="module")
def checkpoint_dir(tmp_path_factory):
    cfg = compose_config([])
    path = tmp_path_factory.mktemp("run")
    checkpoint_for(agent_for(cfg), exploration_for(cfg), {}, cfg).save(path / CHECKPOINT_DIR / BEST)
    return path


@pytest.mark.parametrize(("override", "key"), BAD_VALUES)
def test_a_value_out_of_range_is_one_line_naming_the_key(checkpoint_dir, capsys, override, key):
    assert evaluate([f"checkpoint={checkpoint_dir}", override]) == 2
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"error: {key} "), lines
    assert not (checkpoint_dir / CHECKPOINT_DIR / "eval.json").exists()


def test_the_good_values_next_to_them_pass():
    from circle_agent.run.config import validate

    validate(
        compose_config(
            ["seed=4294967295", "env.control_timestep=0.02", "eval.steps=1", "eval.window_start=0",
             "optim.lr_end=1e-4", "optim.lr_decay_frames=1"]
        )
    )
