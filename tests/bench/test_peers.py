"""The peers' table reads its runs' results; the JAX floor computes the project's step."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

from circle_agent.bench import peers


def test_an_unknown_peer_is_refused_in_one_line(capsys):
    assert peers.main(["peers=sb3,rllib"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "rllib" in err and "sb3" in err


def test_help_prints_the_usage_and_runs_nothing(monkeypatch, capsys):
    def launched(*args, **kwargs):
        raise AssertionError("--help started a run")

    monkeypatch.setattr(peers.subprocess, "run", launched)
    assert peers.main(["--help"]) == 0
    out = capsys.readouterr().out
    assert "seeds=31,32,33" in out and "``" not in out


def test_the_table_gives_medians_and_the_peers_ratios(monkeypatch, capsys):
    keys = ("frames", "wall_s", "first_frames", "first_wall_s")
    ours = {31: (50_176, 30.0, 256, 4.0), 32: (45_056, 20.0, 256, 5.0),
            33: (75_008, 40.0, 256, 4.0)}
    sb3 = {31: (40_000, 45.0, 32, 3.0), 32: (40_000, 60.0, 32, 4.0), 33: (40_000, 30.0, 32, 3.0)}
    monkeypatch.setattr(peers, "run_ours", lambda seed, _: dict(zip(keys, ours[seed],
                                                                    strict=True)))
    monkeypatch.setattr(peers, "run_peer", lambda peer, seed, _: None if seed == 33 else dict(
        zip(keys, sb3[seed], strict=True)))
    assert peers.main(["peers=sb3"]) == 0
    result = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert result["medians"]["ours"]["wall_s"] == 30.0
    assert result["medians"]["sb3"]["wall_s"] == 52.5  # seed 33 never circled: left out
    per_frame_ours = sorted(1e3 * w / f for f, w, _, _ in ours.values())[1]
    per_frame_sb3 = (45.0 / 40_000 + 60.0 / 40_000) / 2 * 1e3
    assert result["ratios"]["sb3"]["wall"] == pytest.approx(52.5 / 30.0, abs=1e-3)
    assert result["ratios"]["sb3"]["per_frame"] == pytest.approx(
        per_frame_sb3 / per_frame_ours, abs=1e-3)
    # After the first batch: the seconds and frames before it left out.
    after_ours = sorted(1e3 * (w - w0) / (f - f0) for f, w, f0, w0 in ours.values())[1]
    after_sb3 = (42.0 / 39_968 + 56.0 / 39_968) / 2 * 1e3
    assert result["ratios"]["sb3"]["per_frame_after_first"] == pytest.approx(
        after_sb3 / after_ours, abs=1e-3)


def test_our_run_is_read_from_its_summary_with_its_first_batch(monkeypatch):
    """Frames and seconds to circling from the process's start, and the first batch: its
    age then and the batch's frames (``collector.frames_per_batch`` of the config the run
    recorded, overrides included)."""
    seen = []

    def trained(command, **kwargs):
        seen.append(command)
        run_dir = Path(next(a for a in command if a.startswith("hydra.run.dir=")).split("=")[1])
        (run_dir / "summary.json").write_text(json.dumps({
            "first_circling_frames": 30_208, "first_circling_wall_time_s": 6.5,
            "process_at_start_s": 2.25, "process_to_first_batch_s": 3.5,
        }))
        (run_dir / ".hydra").mkdir()  # as Hydra records the composed config
        (run_dir / ".hydra" / "config.yaml").write_text(
            "collector:\n  frames_per_batch: 128\n  total_frames: 200000\n")
        return subprocess.CompletedProcess(command, 0, "", "")

    monkeypatch.setattr(peers.subprocess, "run", trained)
    result = peers.run_ours(31, ["collector.frames_per_batch=128"])
    assert result == {"frames": 30_208, "wall_s": 8.75, "first_frames": 128,
                      "first_wall_s": 3.5}
    assert "seed=31" in seen[0] and "collector.frames_per_batch=128" in seen[0]
    assert peers.per_frame_after_first_ms(result) == pytest.approx(1e3 * 5.25 / 30_080)


def python_prints(code: str) -> str:
    """What ``python -c code`` prints (a process of its own: JAX holds XLA to one thread)."""
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=300)
    assert done.returncode == 0, done.stderr[-800:]
    return done.stdout


def test_the_jax_floor_takes_descending_steps():
    """The jitted step is the project's DQN step: on a fixed buffer its loss falls."""
    pytest.importorskip("jax")
    pytest.importorskip("optax")
    code = (
        "import jax, sys; from circle_agent.bench import jax_update as j; "
        "from tests.conftest import compose_config; "
        "run, carry = j.jitted_update(compose_config([]), 4, 21); key = jax.random.PRNGKey(0); "
        "first = None\n"
        "for i in range(60):\n"
        "    key, k = jax.random.split(key); carry, losses = run(carry, k)\n"
        "    first = first if first is not None else float(losses[0])\n"
        "print(first, float(losses[-1]))"
    )
    first, last = map(float, python_prints(code).split())
    assert last < first


def test_the_jax_floor_computes_the_default_networks_q_values():
    """The jitted step's MLP, LayerNorm included, gives the project's network's Q-values
    for the same parameters."""
    pytest.importorskip("jax")
    code = (
        "import numpy, torch; from circle_agent.bench import jax_update as j; "
        "from circle_agent.dqn.network import make_q_network; "
        "from tests.conftest import compose_config\n"
        "cfg = compose_config([]); assert cfg.network.layer_norm\n"
        "net = make_q_network(cfg.network, 4, 21); torch.manual_seed(0)\n"
        "kinds = (torch.nn.Linear, torch.nn.LayerNorm)\n"
        "modules = [m for m in net.modules() if isinstance(m, kinds)]\n"
        "for m in modules: [p.data.normal_() for p in m.parameters()]\n"
        "layers = []\n"
        "for m in modules:\n"
        "    w, b = (p.detach().numpy().copy() for p in m.parameters())\n"
        "    if isinstance(m, torch.nn.Linear): layers.append({'w': w.T, 'b': b})\n"
        "    else: layers[-1] |= {'scale': w, 'shift': b}\n"
        "x = torch.randn(64, 4)\n"
        "from tensordict import TensorDict\n"
        "ours = net(TensorDict(observation=x, batch_size=[64]))['action_value'].detach().numpy()\n"
        "theirs = numpy.asarray(j.q_values(layers, x.numpy()))\n"
        "print(sum('scale' in layer for layer in layers), float(abs(ours - theirs).max()))"
    )
    norms, gap = python_prints(code).split()
    assert int(norms) == 2
    assert float(gap) < 1e-3


def test_sb3_is_given_the_projects_learning_rate_schedule():
    from circle_agent.bench.peer import learning_rate
    from tests.conftest import compose_config

    assert learning_rate(compose_config(["optim.lr_end=null"]).optim, 200_000) == 0.005
    schedule = learning_rate(compose_config(["optim.lr_end=0.0005"]).optim, 200_000)
    assert schedule(1.0) == pytest.approx(0.005)
    assert schedule(0.5) == pytest.approx(0.00275)
    assert schedule(0.0) == pytest.approx(0.0005)


def test_the_jax_floor_times_each_turn_it_is_given():
    """Served, the floor answers each request with one repeat's ms per step, and ends
    once the bench is done with it."""
    pytest.importorskip("jax")
    pytest.importorskip("optax")
    from circle_agent.bench.__main__ import jax_update_floor

    with jax_update_floor([], steps=16) as floor:
        times = [floor.repeat() for _ in range(3)]
    assert floor.facts["update_jax_steps_per_call"] == 4 and floor.facts["update_jax_layer_norm"]
    assert all(0 < ms < 1000 for ms in times)
    assert floor.process.returncode == 0  # its input closed, it returned


def test_the_floors_turns_come_after_the_steps_of_each_round():
    from circle_agent.bench.timing import interleaved_ms_rounds

    order = []
    steps = {"a": (lambda: order.append("a"), 1, 1), "b": (lambda: order.append("b"), 2, 2)}

    def elsewhere() -> float:
        order.append("floor")
        return 7.0

    rounds = interleaved_ms_rounds(steps, 3, {"floor": elsewhere})
    assert order[-(3 * 4):] == ["a", "b", "b", "floor"] * 3  # after the warm-up calls
    assert rounds["floor"] == [7.0, 7.0, 7.0]
    assert len(rounds["a"]) == len(rounds["b"]) == 3
