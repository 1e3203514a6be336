"""Sweeps through Hydra's launcher plugins: each job writes its own complete run dir."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from tests.conftest import REPO_ROOT, TINY_RUN, run_module

pytestmark = pytest.mark.slow  # launcher plugins start sweeps of training jobs


def assert_complete_runs(sweep_dir: Path, seeds: list[int]) -> None:
    for job in range(len(seeds)):
        run_dir = sweep_dir / str(job)
        summary = json.loads((run_dir / "summary.json").read_text())
        assert summary["frames"] == 640
        assert (run_dir / "checkpoints" / "latest.pt").is_file()
        assert list((run_dir / "wandb").glob("offline-run-*"))
    seeds_run = sorted(
        int(line.split("=")[1])
        for job in range(len(seeds))
        for line in (sweep_dir / str(job) / ".hydra" / "overrides.yaml").read_text().split()
        if line.startswith("seed=")
    )
    assert seeds_run == seeds


@pytest.mark.parametrize(
    "launcher",
    [
        # local worker processes (joblib's loky backend), two at a time
        ["hydra/launcher=joblib", "hydra.launcher.n_jobs=2"],
        # submitit's local executor: the code path of submitit_slurm without SLURM
        ["hydra/launcher=submitit_local", "hydra.launcher.timeout_min=10"],
    ],
    ids=["joblib", "submitit_local"],
)
def test_sweep_through_a_launcher_plugin(tmp_path, launcher):
    sweep_dir = tmp_path / "sweep"
    result = run_module(
        "circle_agent.train",
        ["-m", *launcher, "seed=0,1", *TINY_RUN, f"hydra.sweep.dir={sweep_dir}"],
        REPO_ROOT,
        timeout=600,
    )
    assert result.returncode == 0, result.stderr[-2000:]
    assert_complete_runs(sweep_dir, [0, 1])


def test_slurm_launcher_composes():
    """``hydra/launcher=submitit_slurm`` is installed and takes SLURM options."""
    result = run_module(
        "circle_agent.train",
        [
            "hydra/launcher=submitit_slurm",
            "hydra.launcher.partition=cpu",
            "hydra.launcher.cpus_per_task=4",
            "train.num_threads=4",
            "--cfg",
            "all",
        ],
        REPO_ROOT,
        timeout=120,
    )
    assert result.returncode == 0, result.stderr[-2000:]
    assert "hydra_submitit_launcher.submitit_launcher.SlurmLauncher" in result.stdout
    assert "partition: cpu" in result.stdout
    assert "num_threads: 4" in result.stdout
