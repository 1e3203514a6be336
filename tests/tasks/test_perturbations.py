"""Robustness as an evaluation: perturbations of the greedy rollout's own step path."""

from __future__ import annotations

import json

import numpy as np
import pytest

from circle_agent.dqn.network import q_value_actor, q_value_net
from circle_agent.tasks.turtlebot.perturbations import SWEEP, Perturbation
from tests.conftest import compose_config, constant_q_network_for, task_for

SHORT = ["eval.steps=700", "eval.window_start=100"]


def test_a_delay_commands_the_omega_chosen_that_many_steps_ago():
    steps = Perturbation(delay=3).start(0)
    chosen = [0.1 * k for k in range(8)]
    applied = [steps.commanded(omega) for omega in chosen]
    # Until three commands have gone by, the robot keeps the first one it was sent.
    assert applied == pytest.approx([0.0, 0.0, 0.0, 0.0, 0.1, 0.2, 0.3, 0.4])
    slipping = Perturbation(slip=(-0.2, 0.0)).start(0)
    assert slipping.commanded(0.5) == pytest.approx(0.4)


def test_odometry_drift_grows_by_its_rate_and_noise_has_its_spread():
    drifting = Perturbation(drift=2.0).start(1)
    for _ in range(500):
        drifting.commanded(0.0)
    position, _ = drifting.sensed(np.zeros(2), np.array([1.0, 0.0]))
    assert np.linalg.norm(position) == pytest.approx(1.0)  # 2 m per 1000 steps, 500 steps
    noisy = Perturbation(position_noise=0.5, heading_noise=0.2).start(2)
    seen = [noisy.sensed(np.zeros(2), np.array([1.0, 0.0])) for _ in range(4000)]
    positions = np.array([p for p, _ in seen])
    yaws = np.array([np.arctan2(h[1], h[0]) for _, h in seen])
    assert positions.std(0) == pytest.approx([0.5, 0.5], rel=0.05)
    assert yaws.std() == pytest.approx(0.2, rel=0.05)


def test_no_perturbation_drives_the_unperturbed_path():
    task = task_for(compose_config(SHORT))
    network = constant_q_network_for(compose_config(SHORT), 11)
    plain, perturbed = task.make_evaluator(), task.perturbed_evaluator(Perturbation())
    a = plain(network, q_value_net(network))
    b = perturbed(network, q_value_net(network))
    np.testing.assert_array_equal(a.trajectory, b.trajectory)


def test_the_robot_feels_the_speed_error_and_the_control_period():
    cfg = compose_config(SHORT)
    task = task_for(cfg)
    network = constant_q_network_for(cfg, 10)  # omega 0: straight ahead

    def step_length(perturbation: Perturbation) -> float:
        path = task.perturbed_evaluator(perturbation)(network, q_value_net(network)).trajectory
        return float(np.linalg.norm(path[101] - path[100]))

    # 0.3 m/s for 0.1 s, less the wheels' small slip in MuJoCo.
    assert step_length(Perturbation()) == pytest.approx(0.03, rel=0.01)
    assert step_length(Perturbation(speed_error=-0.33)) == pytest.approx(0.0201, rel=0.01)
    assert step_length(Perturbation(control_timestep=0.2)) == pytest.approx(0.06, rel=0.01)


def test_the_oracle_loses_its_circle_to_a_long_delay_and_keeps_it_under_slip():
    task = task_for(compose_config([]))
    oracle = q_value_actor(task.oracle(), task.n_actions)

    def error(perturbation: Perturbation) -> float:
        evaluation = task.perturbed_evaluator(perturbation)(oracle, q_value_net(oracle))
        return float(evaluation.metrics.radius_error)

    clean = error(Perturbation())
    assert clean < 0.002
    assert error(Perturbation(delay=10)) > 50 * clean
    assert error(Perturbation(slip=(0.2, 0.0))) < 0.01


def test_every_named_perturbation_changes_something():
    for name, levels in SWEEP.items():
        assert len(levels) >= 3, name
        assert all(perturbation != Perturbation() for _, perturbation in levels), name


def test_the_evaluate_cli_prints_the_robustness_table(tmp_path, capsys):
    from circle_agent.run.checkpoint import BEST, CHECKPOINT_DIR
    from circle_agent.run.evaluate_cli import main as evaluate
    from tests.conftest import agent_for, checkpoint_for, exploration_for

    cfg = compose_config(SHORT)
    checkpoint_for(agent_for(cfg), exploration_for(cfg), {}, cfg).save(
        tmp_path / CHECKPOINT_DIR / BEST
    )
    assert evaluate([f"checkpoint={tmp_path}", "robustness=true", f"out={tmp_path}"]) == 0
    table = capsys.readouterr().out.splitlines()
    assert table[0].startswith("| perturbation | strength | circling | radius error (m) |")
    rows = json.loads((tmp_path / "robustness.json").read_text())
    assert len(table) == 2 + len(rows) == 3 + sum(len(levels) for levels in SWEEP.values())
    assert rows[0]["perturbation"] == "none"
    assert set(rows[0]["oracle"]) == set(rows[0]["policy"]) == {
        "circling", "radius_error", "center_offset"}
    assert (tmp_path / "robustness.png").stat().st_size > 0
    assert evaluate([f"checkpoint={tmp_path}", "robustness=maybe"]) == 2
