"""Rendered evaluation rollouts (MuJoCo's renderer, OSMesa on a CPU)."""

from __future__ import annotations

import ctypes.util
import itertools
import os
import subprocess
import sys

import numpy as np
import pytest
from PIL import Image, ImageSequence

from circle_agent.run.checkpoint import BEST, CHECKPOINT_DIR
from circle_agent.tasks.turtlebot.video import can_write_mp4
from tests.conftest import (
    REPO_ROOT,
    agent_for,
    checkpoint_for,
    compose_config,
    exploration_for,
    run_module,
)

HAS_OSMESA = ctypes.util.find_library("OSMesa") is not None


def require_osmesa() -> None:
    if not HAS_OSMESA:
        if os.environ.get("CIRCLE_AGENT_REQUIRE_RENDERING"):
            pytest.fail("libOSMesa is required (.ci/run installs libosmesa6)")
        pytest.skip("libOSMesa not installed")


@pytest.fixture
def checkpoint_dir(tmp_path):
    cfg = compose_config([])
    agent = agent_for(cfg)
    checkpoint_for(agent, exploration_for(cfg), {}, cfg).save(tmp_path / CHECKPOINT_DIR / BEST)
    return tmp_path


def test_rendered_rollout_has_the_expected_frames(checkpoint_dir):
    require_osmesa()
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
    assert frames[0].shape == (480, 480, 3)  # the default eval.video_width x _height
    changes = [np.abs(a.astype(int) - b.astype(int)).sum() for a, b in itertools.pairwise(frames)]
    assert all(change > 0 for change in changes)  # the robot moves from frame to frame
    if not can_write_mp4():  # the dev extra installs imageio[ffmpeg]
        assert not os.environ.get("CIRCLE_AGENT_REQUIRE_RENDERING"), "imageio[ffmpeg] missing"
        return
    import imageio.v2 as imageio

    movie = imageio.mimread(checkpoint_dir / CHECKPOINT_DIR / "eval_rollout.mp4")
    assert len(movie) == len(frames) and movie[0].shape == (480, 480, 3)
    # The same pictures, up to H.264's losses.
    assert np.abs(movie[-1].astype(int) - frames[-1].astype(int)).mean() < 8


def test_video_without_a_renderer_is_a_clear_error(checkpoint_dir):
    result = run_module(
        "circle_agent.evaluate",
        [f"checkpoint={checkpoint_dir}", "eval.video=true"],
        REPO_ROOT,
        env={"MUJOCO_GL": "disable"},
    )
    assert result.returncode == 2
    assert "MUJOCO_GL=osmesa" in result.stderr.strip().splitlines()[-1]


def ring_pixels(frame: np.ndarray) -> np.ndarray:
    """The target ring's green (MJCF material ``target``, lit)."""
    r, g, b = (frame[..., i].astype(int) for i in range(3))
    return (g > 180) & (r < 150) & (b < 150)


def trail_pixels(frame: np.ndarray) -> np.ndarray:
    """The trail's light blue (``video.TRAIL_RGBA``, lit)."""
    r, g, b = (frame[..., i].astype(int) for i in range(3))
    return (b > 200) & (g > 150) & (r < 150)


def render_in_a_process(script: str, tmp_path) -> np.ndarray:
    """The frames that ``script`` saves to ``argv[1]``, rendered in a process of its own
    (MuJoCo picks its GL backend at import)."""
    require_osmesa()
    out = tmp_path / "frames.npy"
    result = subprocess.run(
        [sys.executable, "-c", script, str(out)],
        cwd=REPO_ROOT,
        env={**os.environ, "MUJOCO_GL": "osmesa"},
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert result.returncode == 0, result.stderr[-2000:]
    return np.load(out)


_RENDER_A_STRAIGHT_DRIVE = """
import sys
import numpy as np
from tests.conftest import compose_config
from circle_agent.tasks.turtlebot.video import render_rollout

cfg = compose_config(["eval.video_every=50"])
positions = np.column_stack([np.linspace(0.0, 2.0, 101), np.zeros(101)])
headings = np.tile([1.0, 0.0], (101, 1))
np.save(sys.argv[1], np.stack(render_rollout(cfg.env, cfg.eval, positions, headings)))
"""


def test_frames_show_the_whole_ring_with_a_margin_and_the_path_as_a_trail(tmp_path):
    """A straight drive from the origin to (2, 0) m, rendered at the default size (in a
    process of its own: MuJoCo picks its GL backend at import): the ring (radius
    3 m) spans the frame with a margin on every side, and the trail grows along +x
    from the frame's centre."""
    from circle_agent.tasks.turtlebot.video import RING_MARGIN

    frames = render_in_a_process(_RENDER_A_STRAIGHT_DRIVE, tmp_path)
    assert frames.shape == (3, 480, 480, 3)
    ys, xs = np.nonzero(ring_pixels(frames[0]))
    for low, high in ((xs.min(), xs.max()), (ys.min(), ys.max())):
        assert low > 20 and high < 460  # inside the frame, with a margin
        # The ring's diameter over the frame's side: 1 / RING_MARGIN, within a few pixels.
        np.testing.assert_allclose((high - low) / 480, 1 / RING_MARGIN, atol=0.02)
    trails = [trail_pixels(frame) for frame in frames]
    assert trails[0].sum() < trails[1].sum() < trails[2].sum()  # the path so far, growing
    ys, xs = np.nonzero(trails[2])
    metres_per_pixel = 2 * RING_MARGIN * 3.0 / 480
    assert abs(ys.mean() - 240) < 3  # along y = 0 ...
    assert xs.min() < 250 and abs(xs.max() * metres_per_pixel - (2.0 + RING_MARGIN * 3.0)) < 0.3


_RENDER_A_GOAL_SWITCH = """
import sys
import numpy as np
from tests.conftest import compose_config
from circle_agent.tasks.turtlebot.video import render_rollout

cfg = compose_config(["eval.video_every=50"])
positions = np.zeros((101, 2))
headings = np.tile([1.0, 0.0], (101, 1))
goals = np.tile(np.float32([3.0, 0.0, 0.0]), (101, 1))
goals[50:] = [1.5, 2.0, 0.0]  # switched at step 50: 1.5 m about (2, 0)
np.save(sys.argv[1], np.stack(render_rollout(cfg.env, cfg.eval, positions, headings, goals)))
"""


def test_a_switched_goal_moves_the_drawn_circle(tmp_path):
    """Frames before the switch show the 3 m circle about the origin; after it, the
    1.5 m circle about (2, 0) m: half the diameter, its centre 2 m to the right."""
    from circle_agent.tasks.turtlebot.video import RING_MARGIN

    frames = render_in_a_process(_RENDER_A_GOAL_SWITCH, tmp_path)
    metres_per_pixel = 2 * RING_MARGIN * 3.0 / 480  # the view still frames the 3 m circle
    before, after = (np.nonzero(ring_pixels(frames[i])) for i in (0, 2))
    width_before = (before[1].max() - before[1].min()) * metres_per_pixel
    width_after = (after[1].max() - after[1].min()) * metres_per_pixel
    assert width_before == pytest.approx(6.0, abs=0.2)
    assert width_after == pytest.approx(3.0, abs=0.2)
    centre_after = ((after[1].max() + after[1].min()) / 2 - 240) * metres_per_pixel
    assert centre_after == pytest.approx(2.0, abs=0.15)
