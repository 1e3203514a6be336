"""The offline sweep dashboard, built from a real 2 x 2 sweep and opened in headless Chromium."""

from __future__ import annotations

import os
import re
import shutil
import subprocess

import pytest

from circle_agent.reporting.dashboard import find_jobs, group_table, write_report
from tests.conftest import REPO_ROOT, TINY_RUN, run_module

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


@pytest.fixture(scope="module")
def sweep(tmp_path_factory):
    sweep_dir = tmp_path_factory.mktemp("sweep") / "sweep"
    result = run_module(
        "circle_agent.train",
        [
            "-m",
            *TINY_RUN,
            "reward=inverse_cap10,tangential",
            "seed=0,1",
            f"hydra.sweep.dir={sweep_dir}",
        ],
        REPO_ROOT,
        timeout=600,
    )
    assert result.returncode == 0, result.stderr[-3000:]
    return sweep_dir


def test_report_groups_jobs_by_overrides_but_seed(sweep):
    jobs = find_jobs(sweep)
    assert len(jobs) == 4
    rows = group_table({g: [j for j in jobs if j.group == g] for g in {j.group for j in jobs}})
    assert sorted(row["group"] for row in rows) == ["reward=inverse_cap10", "reward=tangential"]
    assert all(row["seeds"] == "2" for row in rows)
    assert all(re.match(r"[-\d.e+]+ \[", row["radius error (m)"]) for row in rows)
    assert all(re.match(r"\d/2$", row["circling"]) for row in rows)  # seeds circling
    # Policy-map spread from each job's figures/policy_map_final.npy; a constant omega gives 0.
    assert all(re.match(r"[\d.e+-]+ \[", row["policy map spread (std omega)"]) for row in rows)


def chromium(tmp_path, *args: str) -> subprocess.CompletedProcess:
    """Headless Chromium on ``args`` (skipped without it, unless CI requires it)."""
    if CHROMIUM is None:
        if os.environ.get("CIRCLE_AGENT_REQUIRE_CHROMIUM"):
            pytest.fail("chromium is required (.ci/run installs it)")
        pytest.skip("chromium not installed")
    return subprocess.run(
        [
            CHROMIUM,
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            f"--user-data-dir={tmp_path / 'chromium'}",
            *args,
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )


def test_report_html_has_the_table_and_all_its_images(sweep, tmp_path):
    report = write_report(sweep)
    text = report.read_text()
    images = re.findall(r'<img src="([^"]+)"', text)
    assert len(images) >= 4 + 2  # four trajectories, at least two learning curves
    for name in images:
        assert (report.parent / name).is_file(), name
    assert text.count("wandb sync ") == 4
    dom = chromium(tmp_path, "--dump-dom", report.as_uri()).stdout
    assert f'data-images="{len(images)}/{len(images)}"' in dom  # every image loaded
    assert '<table id="groups">' in dom and dom.count("<tr>") == 3


def test_the_one_run_report_shows_units_the_threshold_and_the_runs_figures(sweep, tmp_path):
    import matplotlib.image

    run = next(job.path for job in find_jobs(sweep) if job.seed == "0")
    report = write_report(run)
    text = report.read_text()
    words = " ".join(text.split())
    assert "1 job in 1 group" in words and "at most 0.25 m and at least one lap" in words
    assert "<th>radius error (m)</th>" in text and "<th>centre offset (m)</th>" in text
    # One seed: values, not ranges; frames with thousands separators.
    row = re.search(r"<tbody><tr>(.*?)</tr>", text).group(1)
    assert "[" not in row
    assert re.search(r"<td>1/1 at \d{1,3}(,\d{3})*</td>|<td>0/1</td>", row)
    for figure in ("trajectory", "returns", "epsilon", "policy map final", "reward profile"):
        assert f": {figure}</figcaption>" in text, figure
    images = re.findall(r'<img src="([^"]+)"', text)
    dom = chromium(tmp_path, "--dump-dom", report.as_uri()).stdout
    assert f'data-images="{len(images)}/{len(images)}"' in dom
    shot = tmp_path / "report.png"
    chromium(tmp_path, "--window-size=1400,2600", f"--screenshot={shot}", report.as_uri())
    assert matplotlib.image.imread(shot).shape[:2] == (2600, 1400)


def test_report_cli_and_bad_path(sweep, tmp_path):
    result = run_module("circle_agent.report", [str(sweep)], REPO_ROOT)
    assert result.returncode == 0 and result.stdout.strip().endswith("report.html")
    bad = run_module("circle_agent.report", [str(tmp_path)], REPO_ROOT)
    assert bad.returncode == 2 and str(tmp_path) in bad.stderr
    assert "no readable run dir" in bad.stderr
    missing = run_module("circle_agent.report", [str(tmp_path / "no_such_dir")], REPO_ROOT)
    assert missing.returncode == 2
    assert missing.stderr.strip().splitlines()[-1].endswith("no_such_dir: does not exist")


def test_report_finds_the_jobs_of_several_sweeps(tmp_path):
    """A folder of sweeps (``outputs/multirun``) gives one report over all of them."""
    for sweep, preset in (("a", "report_directional"), ("b", "report_uniform")):
        for seed in (0, 1):
            run_dir = tmp_path / sweep / f"seed{seed}"
            (run_dir / ".hydra").mkdir(parents=True)
            (run_dir / ".hydra" / "overrides.yaml").write_text(
                f"- experiment={preset}\n- seed={seed}\n"
            )
            (run_dir / "summary.json").write_text('{"frames": 10}')
    jobs = find_jobs(tmp_path)
    assert len(jobs) == 4
    assert sorted({job.group for job in jobs}) == [
        "experiment=report_directional",
        "experiment=report_uniform",
    ]
    assert sorted(job.seed for job in jobs) == ["0", "0", "1", "1"]
