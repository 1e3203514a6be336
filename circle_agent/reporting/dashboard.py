"""Offline dashboard of a run dir or a sweep: ``python -m circle_agent.report PATH``.

Reads what every job left in its run dir -- ``.hydra/overrides.yaml``,
``scalars.csv`` (every logged scalar), ``summary.json`` and
``figures/trajectory.png`` -- without re-running anything. Jobs are grouped
by their overrides except ``seed``. Writes ``PATH/report/report.html`` with
the PNGs it shows beside it: learning curves as mean and min-max band over
the seeds of each group, a table of the final evaluation per group (median,
min, max), every job's greedy trajectory, and each job's offline wandb
folders with the ``wandb sync`` command that uploads them.
"""

from __future__ import annotations

import html
import json
import shutil
import statistics
import sys
import textwrap
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml
from omegaconf import OmegaConf
from omegaconf.errors import OmegaConfBaseException

from circle_agent.common.plots import plt, save_figure
from circle_agent.common.scalars import SCALARS_CSV, read_scalars
from circle_agent.reporting.study_page import is_study_dir, study_section

REPORT_DIR = "report"
CURVES = {
    "eval/radius_error": "radius error of the greedy rollout (m)",
    "eval/return": "return of the greedy rollout",
    "train/episode_return": "training episode return",
}
TABLE = {
    "return": "return",
    "radius_error": "radius error (m)",
    "center_offset": "centre offset (m)",
    "laps": "laps",
    "circling": "circling",
}
"""The final evaluation's metrics in the table, and their column names (with units)."""
THRESHOLD = 0.25
"""The circling test's radius error (m) when a job's config does not say
(``eval.circling_max_radius_error``)."""
RUN_FIGURES = ("returns", "epsilon", "policy_map_final", "reward_profile")
"""The run's own figures (``figures/<name>.png``) shown for each job where they exist."""
DAMAGED = (OSError, ValueError, TypeError, KeyError, yaml.YAMLError, OmegaConfBaseException)
"""What reading a damaged or half-written file raises (``UnicodeDecodeError`` and
``json.JSONDecodeError`` are ``ValueError``\\ s)."""


@dataclass
class Job:
    """What one run dir holds."""

    path: Path
    overrides: list[str]
    scalars: dict[str, list[tuple[int, float]]]
    summary: dict
    wandb_runs: list[Path] = field(default_factory=list)
    shared: frozenset[str] = frozenset()
    """Overrides every job of the report has; left out of group names."""
    problems: list[str] = field(default_factory=list)
    """``"<file>: <what is wrong>"`` for each damaged file of the job read around."""

    @property
    def group(self) -> str:
        kept = [
            o
            for o in self.overrides
            if o.split("=")[0].lstrip("+~") != "seed" and o not in self.shared
        ]
        return " ".join(sorted(kept)) or "(defaults)"

    @property
    def seed(self) -> str:
        return next((o.split("=", 1)[1] for o in self.overrides if o.startswith("seed=")), "0")


def find_jobs(path: Path, problems: list[str] | None = None) -> list[Job]:
    """The run dirs at or below ``path``: a run dir, a sweep dir of run dirs, or a
    folder of sweeps (e.g. ``outputs/multirun``, to compare sweeps in one report).

    A job whose ``summary.json`` or ``.hydra/overrides.yaml`` does not read is
    left out and named in ``problems`` (``"<file>: <error>"``); unreadable rows
    of a ``scalars.csv`` are skipped and named in the job's ``problems``.
    """
    problems = [] if problems is None else problems
    candidates = (
        [path]
        if (path / "summary.json").is_file() and not is_study_dir(path)
        else sorted(p.parent for p in path.rglob("summary.json") if not is_study_dir(p.parent))
    )
    jobs = [job for job in (_read_job(run_dir, problems) for run_dir in candidates) if job]
    if len(jobs) > 1:
        shared = frozenset.intersection(*(frozenset(job.overrides) for job in jobs))
        for job in jobs:
            job.shared = shared
    return jobs


def _read_job(run_dir: Path, problems: list[str]) -> Job | None:
    file = run_dir / "summary.json"
    try:
        summary = json.loads(file.read_text())
        if not isinstance(summary, dict):
            raise ValueError(f"expected a JSON object, got {type(summary).__name__}")
        file = run_dir / ".hydra" / "overrides.yaml"
        overrides = OmegaConf.to_container(OmegaConf.load(file)) if file.exists() else []
        if not isinstance(overrides, list):
            raise ValueError(f"expected a list of overrides, got {type(overrides).__name__}")
        overrides = [str(o) for o in overrides if not str(o).startswith("hydra.")]
    except DAMAGED as error:
        problems.append(f"{file}: {_first_line(error)} (job left out)")
        return None
    job = Job(
        path=run_dir,
        overrides=overrides,
        scalars={},
        summary=summary,
        wandb_runs=sorted((run_dir / "wandb").glob("offline-run-*")),
    )
    file = run_dir / SCALARS_CSV
    if file.exists():
        bad_rows: list[int] = []
        try:
            job.scalars = read_scalars(file, bad_rows)
        except DAMAGED as error:
            job.problems.append(f"{file}: {_first_line(error)} (no curves for this job)")
        if bad_rows:
            lines = ", ".join(map(str, bad_rows[:5])) + (" ..." if len(bad_rows) > 5 else "")
            job.problems.append(f"{file}: unreadable rows skipped (line {lines})")
    return job


def _first_line(error: BaseException) -> str:
    text = str(error).strip().splitlines()
    return f"{type(error).__name__}: {text[0] if text else ''}"


def group_jobs(jobs: list[Job]) -> dict[str, list[Job]]:
    groups: dict[str, list[Job]] = {}
    for job in jobs:
        groups.setdefault(job.group, []).append(job)
    return groups


def plot_curves(
    groups: dict[str, list[Job]], name: str, label: str, path: Path, threshold: float | None = None
) -> Path | None:
    """Mean over the seeds of each group and the min-max band, on a common step grid; each
    group's median first circling as a dotted vertical line, and ``threshold`` (the
    circling test's radius error) as a dashed horizontal one."""
    fig, ax = plt.subplots(figsize=(6.4, 3.6), dpi=110)
    drawn = False
    for group, jobs in groups.items():
        series = [np.array(job.scalars[name]) for job in jobs if job.scalars.get(name)]
        if not series:
            continue
        end = min(s[-1, 0] for s in series)
        steps = np.linspace(min(s[0, 0] for s in series), end, 100)
        values = np.stack([np.interp(steps, s[:, 0], s[:, 1]) for s in series])
        seeds = "1 seed" if len(series) == 1 else f"{len(series)} seeds"
        label_text = textwrap.shorten(group, 70, placeholder=" ...")
        (line,) = ax.plot(steps, values.mean(0), lw=1.5, label=f"{label_text} ({seeds})")
        if len(series) > 1:
            ax.fill_between(steps, values.min(0), values.max(0), color=line.get_color(), alpha=0.2)
        first = [j.summary["first_circling_frames"] for j in jobs
                 if j.summary.get("first_circling_frames") is not None]
        if first:
            ax.axvline(statistics.median(first), color=line.get_color(), ls=":", lw=1.2,
                       label=f"first circling, {int(statistics.median(first)):,} frames")
        drawn = True
    if not drawn:
        plt.close(fig)
        return None
    if threshold is not None:
        ax.axhline(threshold, color="black", ls="--", lw=0.9,
                   label=f"circling threshold, {threshold:g} m")
        ax.set_yscale("log")
    ax.set_xlabel("frames")
    ax.set_ylabel(label)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    return save_figure(fig, path)


def group_table(groups: dict[str, list[Job]]) -> list[dict[str, str]]:
    """One row per group: median [min, max] of each final evaluation metric."""
    rows = []
    for group, jobs in groups.items():
        row = {"group": group, "seeds": str(len(jobs))}
        for metric, column in TABLE.items():
            values = [
                float(job.summary["final_eval"][metric])
                for job in jobs
                if job.summary.get("final_eval") and metric in job.summary["final_eval"]
            ]
            if metric == "circling":  # how many seeds circle, not a median
                row[column] = f"{int(sum(values))}/{len(values)}" if values else "-"
            else:
                row[column] = _stats(values)
        first = [
            job.summary.get("first_circling_frames")
            for job in jobs
            if job.summary.get("first_circling_frames") is not None
        ]
        row["first circling (frames)"] = f"{len(first)}/{len(jobs)}" + (
            f" at {_stats(first, integers=True)}" if first else ""
        )
        episodes = [e for e in (episodes_to_first_circling(job) for job in jobs) if e is not None]
        row["first circling (episodes per robot)"] = _stats(episodes)
        spreads = [s for s in (policy_spread(job) for job in jobs) if s is not None]
        row["policy map spread (std omega)"] = _stats(spreads)
        rows.append(row)
    return rows


def episodes_to_first_circling(job: Job) -> float | None:
    """Training episodes per robot finished before the first circling evaluation
    (``first_circling_episodes``, the study's ``episodes_to_circling``)."""
    return job.summary.get("first_circling_episodes")


def policy_spread(job: Job) -> float | None:
    """Standard deviation of the final policy map's omegas: near 0 for a constant omega."""
    path = job.path / "figures" / "policy_map_final.npy"
    if not path.exists():
        return None
    try:
        return float(np.load(path).std())
    except DAMAGED as error:
        job.problems.append(f"{path}: {_first_line(error)} (no policy map spread)")
        return None


def _stats(values: list[float], integers: bool = False) -> str:
    """``median [min, max]`` (one value alone: itself); integers with thousands separators."""
    if not values:
        return "-"

    def number(value: float) -> str:
        if integers or abs(value) >= 1000:
            return f"{round(value):,}"
        return f"{value:.3g}"

    if len(values) == 1:
        return number(values[0])
    return f"{number(statistics.median(values))} [{number(min(values))}, {number(max(values))}]"


def threshold_of(jobs: list[Job]) -> float:
    """The circling test's radius error of the jobs' configs (the first that says)."""
    for job in jobs:
        try:
            config = OmegaConf.load(job.path / ".hydra" / "config.yaml")
            return float(config.eval.circling_max_radius_error)
        except (*DAMAGED, AttributeError):
            continue
    return THRESHOLD


def write_report(path: Path) -> Path:
    """Build ``path/report/report.html``; returns its path."""
    if not path.exists():
        raise FileNotFoundError(f"{path}: does not exist")
    problems: list[str] = []
    jobs = find_jobs(path, problems)
    if not jobs:
        found = f" ({len(problems)} damaged: {problems[0]})" if problems else ""
        raise FileNotFoundError(f"{path}: no readable run dir (summary.json) at or below it{found}")
    out = path / REPORT_DIR
    out.mkdir(parents=True, exist_ok=True)
    groups = group_jobs(jobs)
    threshold = threshold_of(jobs)
    curves = [
        plot_curves(groups, name, label, out / f"curve_{name.replace('/', '_')}.png",
                    threshold if name == "eval/radius_error" else None)
        for name, label in CURVES.items()
    ]
    trajectories = []
    for index, job in enumerate(jobs):
        for figure in ("trajectory", *RUN_FIGURES):
            source = job.path / "figures" / f"{figure}.png"
            if source.exists():
                target = out / f"{figure}_{index}.png"
                shutil.copyfile(source, target)
                trajectories.append((job, target, figure.replace("_", " ")))
    rows = group_table(groups)  # reads the jobs' figures/ files, noting damaged ones
    problems += [problem for job in jobs for problem in job.problems]
    for problem in problems:
        print(f"warning: {problem}", file=sys.stderr)
    html_path = out / "report.html"
    page = _html(
        path, rows, groups, [c for c in curves if c], trajectories, jobs, problems, threshold
    )
    heading = "<h2>Final evaluation</h2>"
    page = page.replace(heading, study_section(path, out) + heading)
    html_path.write_text(page)
    return html_path


def _count(n: int, word: str) -> str:
    return f"{n} {word}" + ("" if n == 1 else "s")


def _html(path, rows, groups, curves, trajectories, jobs, problems, threshold) -> str:
    columns = list(rows[0])
    head = "".join(f"<th>{html.escape(c)}</th>" for c in columns)
    body = "".join(
        "<tr>" + "".join(f"<td>{html.escape(row[c])}</td>" for c in columns) + "</tr>"
        for row in rows
    )
    curve_html = "".join(f'<img src="{c.name}" alt="{c.stem}">' for c in curves)
    trajectory_html = "".join(
        f'<figure><img src="{t.name}" alt="{what}"><figcaption>'
        f"{html.escape(job.group)}, seed {html.escape(job.seed)}: {what}</figcaption></figure>"
        for job, t, what in trajectories
    )
    shared = html.escape(" ".join(sorted(jobs[0].shared)) or "none")
    links = "".join(
        f"<li><code>{html.escape(str(run))}</code><br><code>wandb sync {html.escape(str(run))}"
        "</code></li>"
        for job in jobs
        for run in job.wandb_runs
    )
    damaged = "".join(f"<li><code>{html.escape(p)}</code></li>" for p in problems)
    return f"""<!doctype html>
<html><head><meta charset="utf-8"><title>circle_agent report: {html.escape(str(path))}</title>
<style>
body {{ font-family: sans-serif; margin: 2em; max-width: 1400px; }}
table {{ border-collapse: collapse; font-size: 0.9em; }}
th, td {{ border: 1px solid #ccc; padding: 4px 8px; text-align: left; }}
img {{ max-width: 640px; margin: 4px; }} figure {{ display: inline-block; margin: 4px; }}
figure img {{ max-width: 520px; }}
</style></head>
<body>
<h1>circle_agent report</h1>
<p>{_count(len(jobs), "job")} in {_count(len(groups), "group")} under
<code>{html.escape(str(path))}</code>. Values: the final evaluation, as median [min, max]
over the seeds of a group (one seed: its value). Circling: a radius error of at most
{threshold:g} m and at least one lap.</p>
<p>Overrides shared by all jobs: <code>{shared}</code></p>
<h2>Final evaluation</h2>
<table id="groups"><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>
<h2>Learning curves (mean, min-max band)</h2>
{curve_html}
<h2>Each run's figures: its greedy trajectory after training, returns, epsilon, final
policy map, reward</h2>
{trajectory_html}
<h2>Offline wandb runs</h2>
<ul>{links or "<li>none (logger=csv or none)</li>"}</ul>
<h2>Damaged files</h2>
<ul id="damaged">{damaged or "<li>none</li>"}</ul>
<script>
window.addEventListener("load", () => {{
  const images = [...document.images];
  const loaded = images.filter((image) => image.complete && image.naturalWidth > 0).length;
  document.body.dataset.images = loaded + "/" + images.length;
}});
</script>
</body></html>
"""
