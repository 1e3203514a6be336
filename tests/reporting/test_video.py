"""Rendered evaluation rollouts (MuJoCo's renderer, OSMesa on a CPU)."""

from __future__ import annotations

import ctypes.util
import itertools
import os

import numpy as np
import pytest
from PIL import Image, ImageSequence

from circle_agent.run.checkpoint import BEST, CHECKPOINT_DIR
from tests.conftest import (
    REPO_ROOT,
    agent_for,
    checkpoint_for,
    compose_config,
    exploration_for,
    run_module,
)

HAS_OSMESA = ctypes.util.find_library("OSMesa") is not None


@pytest.fixture
def checkpoint_dir(tmp_path):
    cfg = compose_config([])
    agent = agent_for(cfg)
    checkpoint_for(agent, exploration_for(cfg), {}, cfg).save(tmp_path / CHECKPOINT_DIR / BEST)
    return tmp_path


def test_rendered_rollout_has_the_expected_frames(checkpoint_dir):
    if not HAS_OSMESA:
        if os.environ.get("CIRCLE_AGENT_REQUIRE_RENDERING"):
            pytest.fail("libOSMesa is required (.ci/run installs libosmesa6)")
        pytest.skip("libOSMesa not installed")
    result = run_module(
        "circle_agent.evaluate",
        [
            f"checkpoint={checkpoint_dir}",
            "eval.video=true",
            "eval.steps=60",
            "eval.window_start=10",
            "eval.video_every=10",
        ],
        REPO_ROOT,
        env={"MUJOCO_GL": "osmesa"},
    )
    assert result.returncode == 0, result.stderr[-2000:]
    assert "Exception ignored" not in result.stderr  # the GL context was freed before exit
    gif = Image.open(checkpoint_dir / CHECKPOINT_DIR / "eval_rollout.gif")
    frames = [np.asarray(frame.convert("RGB")) for frame in ImageSequence.Iterator(gif)]
    steps = 60 + 1  # the start and 60 steps, unless the robot left early
    assert len(frames) == (steps + 9) // 10
    assert frames[0].shape == (240, 320, 3)
    changes = [np.abs(a.astype(int) - b.astype(int)).sum() for a, b in itertools.pairwise(frames)]
    assert all(change > 0 for change in changes)  # the robot moves from frame to frame


def test_video_without_a_renderer_is_a_clear_error(checkpoint_dir):
    result = run_module(
        "circle_agent.evaluate",
        [f"checkpoint={checkpoint_dir}", "eval.video=true"],
        REPO_ROOT,
        env={"MUJOCO_GL": "disable"},
    )
    assert result.returncode == 2
    assert "MUJOCO_GL=osmesa" in result.stderr.strip().splitlines()[-1]
