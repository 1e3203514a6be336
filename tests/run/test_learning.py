"""The default config learns to circle: a real training run against a measured budget; the
policy it learned, exported, drives the ring from a process without torch."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from circle_agent.run.trainer import train
from tests.conftest import compose_config

pytestmark = pytest.mark.slow  # a real training run to circling

SEED = 0
FRAME_BUDGET = 200_000
"""The default's own budget (its learning rate decays over it, so a shorter one would train
another schedule). Seed 0 of the default config (LayerNorm, the smooth tangential reward,
the averaged network, the decaying learning rate) first circles after 25,088 frames on an
AMD EPYC: frames are deterministic on one CPU, not across CPUs. Seeds 0-9 of the default
need 25k-40k there, and the run stops 2,560 frames after that evaluation
(``eval.overlap_frames``), which it reports at its frame. The budget leaves room for the
floating-point differences of another CPU."""

RECORDED_CPU = "AMD EPYC"
RECORDED = {"first_circling_frames": 25_088, "radius_error": 0.0840185, "laps": 2.3184638}
"""Seed 0's first circling evaluation on the AMD EPYC with the fused update step
(``loss.fast=true``, ``dqn/fused_update.py``): any change to the code that should leave the
arithmetic alone must give it bit for bit. The fused step rounds differently from torchrl's
``DQNLoss`` and autograd (within float rounding, ``tests/dqn/test_fused_update.py``), and a
training run amplifies that, so ``loss.fast=false`` gives other frames. The convergence
study's rows of this config (``smooth_ema_layer_norm_lr_decay``) give the same frames for
seeds 0-4. On another CPU the floats differ and only the budget is checked."""


def cpu_model() -> str:
    for line in (
        Path("/proc/cpuinfo").read_text().splitlines() if Path("/proc/cpuinfo").exists() else []
    ):
        if line.startswith("model name"):
            return line.partition(":")[2].strip()
    return ""


@pytest.fixture(scope="module")
def circling_run(tmp_path_factory):
    """Seed 0 of the default config trained to its first circling evaluation."""
    cfg = compose_config(
        [
            f"seed={SEED}",
            f"collector.total_frames={FRAME_BUDGET}",
            "train.stop_when=circling",
            "train.progress_bar=false",
            "logger=none",
        ]
    )
    run_dir = tmp_path_factory.mktemp("circling")
    return cfg, train(cfg, run_dir), run_dir


def test_default_config_reaches_circling_within_the_budget(circling_run):
    cfg, summary, tmp_path = circling_run
    assert summary["first_circling_frames"] is not None, json.dumps(summary["final_eval"])
    assert summary["first_circling_frames"] <= FRAME_BUDGET
    # Stopped at the first batch ``eval.overlap_frames`` after the forked evaluation's frame.
    overshoot = summary["frames"] - summary["first_circling_frames"]
    assert cfg.eval.overlap_frames <= overshoot < cfg.eval.overlap_frames + 256
    final = summary["final_eval"]
    assert final["circling"] and final["radius_error"] <= 0.25 and final["laps"] >= 1
    if cpu_model() == RECORDED_CPU:  # the same seed, the same numbers, whatever the code's shape
        assert summary["first_circling_frames"] == RECORDED["first_circling_frames"]
        assert final["radius_error"] == pytest.approx(RECORDED["radius_error"], abs=1e-7)
        assert final["laps"] == pytest.approx(RECORDED["laps"], abs=1e-7)
    assert (tmp_path / "checkpoints" / "best.pt").is_file()
    # Episodes per robot, as the study and the dashboard read them: by frame f each of
    # the 32 robots finished at least f / 32 / 500 - 1 (episodes of 500 steps or fewer).
    per_robot = summary["first_circling_frames"] / cfg.env.num_robots / cfg.env.max_steps
    assert per_robot - 1 <= summary["first_circling_episodes"] < 10 * per_robot
    assert summary["first_circling_episodes"] <= summary["episodes"] / cfg.env.num_robots


RECORDED_SEEDS = {
    1: (35_072, 0.2322556),
    2: (30_208, 0.0976418),
    3: (35_072, 0.2432517),
    4: (35_072, 0.0579342),
}
"""Seeds 1-4 of the default on the AMD EPYC: the frames of the first circling evaluation
and its radius error (m), as seed 0's in :data:`RECORDED`: a change meant to leave the
arithmetic alone gives them bit for bit."""


@pytest.mark.skipif(cpu_model() != RECORDED_CPU, reason="recorded on the AMD EPYC")
@pytest.mark.parametrize("seed", sorted(RECORDED_SEEDS))
def test_seeds_one_to_four_circle_at_their_recorded_frames(seed, tmp_path):
    cfg = compose_config(
        [
            f"seed={seed}",
            f"collector.total_frames={FRAME_BUDGET}",
            "train.stop_when=circling",
            "train.progress_bar=false",
            "logger=none",
        ]
    )
    summary = train(cfg, tmp_path)
    frames, radius_error = RECORDED_SEEDS[seed]
    assert summary["first_circling_frames"] == frames
    assert summary["final_eval"]["radius_error"] == pytest.approx(radius_error, abs=1e-7)


CONTROLLER_PROCESS = """
import sys
from circle_agent.deploy import CircleController
controller = CircleController.from_export(sys.argv[1])
print(" ".join(sorted(m for m in sys.modules if m == "torch" or m.startswith("torch."))) or "-")
sys.stdout.flush()
for line in sys.stdin:
    v, omega = controller.step(*(float(value) for value in line.split()))
    print(repr(v), repr(omega), flush=True)
"""


def test_the_exported_policy_drives_the_ring_from_a_process_without_torch(circling_run, tmp_path):
    import subprocess
    import sys

    import numpy as np
    import torch

    from circle_agent.dqn.network import q_value_net
    from circle_agent.run.checkpoint_reader import load_policy
    from circle_agent.run.export_cli import main as export_main
    from circle_agent.tasks.registry import make_task
    from circle_agent.tasks.turtlebot.robots import Robots

    cfg, _, run_dir = circling_run
    assert export_main([f"checkpoint={run_dir}", f"out={tmp_path}"]) == 0
    contract = json.loads((tmp_path / "policy.json").read_text())
    assert contract["observation"]["frame"] == ["x", "y", "cos_yaw", "sin_yaw"]
    assert contract["actions"]["linear_speed"] == 0.3 and contract["control_period_s"] == 0.1

    policy, cfg = load_policy(run_dir)
    task = make_task(cfg)
    action_values = q_value_net(policy)
    # The simulator here, the controller in a process of its own, a pose and a command
    # crossing between them each control step, as on a robot.
    controller = subprocess.Popen(
        [sys.executable, "-c", CONTROLLER_PROCESS, str(tmp_path)],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        assert controller.stdout.readline().strip() == "-"  # no torch module in that process
        robots = Robots(1, **task.robot_kwargs(evaluation=True))
        robots.reset()
        steps = cfg.eval.steps
        positions = [robots.observation()["position"][0].copy()]
        for _ in range(steps):
            seen = robots.observation()
            yaw = float(robots.physics.robot_headings()[0])
            x, y = (float(value) for value in seen["position"][0])
            controller.stdin.write(f"{x!r} {y!r} {yaw!r}\n")
            controller.stdin.flush()
            v, omega = (float(value) for value in controller.stdout.readline().split())
            frame = task.observation({key: value[0] for key, value in seen.items()})
            with torch.no_grad():
                chosen = int(action_values(torch.from_numpy(frame)).argmax())
            assert omega == float(task.action_values[chosen])  # the torch policy's action
            assert v == cfg.env.linear_speed
            robots.step(omega)
            positions.append(robots.observation()["position"][0].copy())
    finally:
        controller.stdin.close()
        controller.wait(timeout=30)
    evaluator = task.make_evaluator()
    evaluation = evaluator(policy, action_values)
    np.testing.assert_array_equal(np.array(positions), evaluation.trajectory)
    assert evaluation.success  # the same path, so the same circling metrics
