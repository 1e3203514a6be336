"""Ray over loopback: a local Ray head, the Ray sweep launcher and ``collector=ray``."""

from __future__ import annotations

import json
import os
import shutil
import socket
import subprocess
from collections.abc import Iterator

import pytest
import ray

from tests.conftest import (
    REPO_ROOT,
    TINY_RUN,
    acts_with_the_learners_weights,
    run_module,
)

from .test_launchers import assert_complete_runs

pytestmark = pytest.mark.slow  # Ray starts a cluster of its own


def free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


@pytest.fixture(scope="module")
def ray_address() -> Iterator[str]:
    """A Ray head on 127.0.0.1 with 2 CPUs, stopped after the module's tests."""
    ray_cli = shutil.which("ray")
    assert ray_cli, "the ray CLI is installed with the project"
    address = f"127.0.0.1:{free_port()}"
    env = {**os.environ, "RAY_USAGE_STATS_ENABLED": "0"}
    subprocess.run(
        [
            ray_cli, "start", "--head", "--node-ip-address", "127.0.0.1",
            "--port", address.split(":")[1], "--num-cpus", "2",
            "--include-dashboard=false", "--disable-usage-stats",
        ],
        check=True, env=env, capture_output=True, timeout=120,
    )  # fmt: skip
    try:
        yield address
    finally:
        # A driver still connected when its raylet stops is killed by Ray, and
        # pytest is the driver of the in-process tests: disconnect it first.
        ray.shutdown()
        subprocess.run([ray_cli, "stop", "--force"], env=env, capture_output=True, timeout=120)


def test_sweep_through_the_ray_launcher(tmp_path, ray_address):
    sweep_dir = tmp_path / "sweep"
    result = run_module(
        "circle_agent.train",
        ["-m", "hydra/launcher=ray_cluster", "seed=0,1", *TINY_RUN, f"hydra.sweep.dir={sweep_dir}"],
        REPO_ROOT,
        timeout=600,
        env={"RAY_ADDRESS": ray_address},
    )
    assert result.returncode == 0, result.stderr[-2000:]
    assert_complete_runs(sweep_dir, [0, 1])


def test_training_with_the_ray_collector(tmp_path, ray_address):
    run_dir = tmp_path / "run"
    result = run_module(
        "circle_agent.train",
        [
            "collector=ray",
            f"collector.address={ray_address}",
            *TINY_RUN,
            f"hydra.run.dir={run_dir}",
        ],
        REPO_ROOT,
        timeout=600,
    )
    assert result.returncode == 0, result.stderr[-2000:]
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["frames"] == 640 and summary["updates"] > 0
    assert (run_dir / "checkpoints" / "latest.pt").is_file()
    assert list((run_dir / "wandb").glob("offline-run-*"))


def test_ray_collectors_act_with_the_learners_weights(ray_address):
    """After ``update_policy_weights_`` the actors' policy is the learner's: with
    epsilon annealed to 0 their actions are the learner's greedy actions."""
    try:
        assert acts_with_the_learners_weights(["collector=ray", f"collector.address={ray_address}"])
    finally:
        ray.shutdown()
