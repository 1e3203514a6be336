"""A study's figures, small PNGs in ``<study dir>/figures/``, drawn with rliable's plots:

- ``intervals.png``: per arm the IQM and 95% CI of frames to circling (censored
  at the budget) and of the final radius error;
- ``profile_radius_error.png``: performance profiles, the fraction of seeds whose
  final radius error is below each threshold, with 95% bands;
- ``radius_error_curves.png``: the IQM over seeds of the evaluations' radius
  error against frames, with 95% bands. Each seed's evaluations are linearly
  interpolated onto a common grid of frames (held at the last value after a
  run's end); the grid spans the latest first evaluation to the latest last one.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np

from circle_agent.study.jobs import Job, read_series

FIGURES = "figures"
GRID_POINTS = 40
DPI = 100
INTERVAL_METRICS = {
    "frames_to_circling": "frames to circling (failed: budget)",
    "final_radius_error": "final radius error (m)",
}


def _save(fig: plt.Figure, path: Path) -> Path:
    fig.savefig(path, dpi=DPI, bbox_inches="tight")
    plt.close(fig)
    return path


def _palette(n: int) -> str:
    """seaborn's colour-blind palette repeats after 10 colours."""
    return "colorblind" if n <= 10 else "tab20"


def _label(arm: str, entry: dict[str, Any]) -> str:
    return f"{arm} ({entry['success_rate']['successes']}/{entry['n']})"


def interval_figure(summary: dict[str, Any], path: Path) -> Path | None:
    """IQM [95% CI] of each arm, from ``summary.json``'s estimates."""
    from rliable import plot_utils

    arms = {arm: entry for arm, entry in summary["arms"].items() if entry["n"]}
    if not arms:
        return None
    points, intervals = {}, {}
    for arm, entry in arms.items():
        label = _label(arm, entry)
        metrics = [entry["metrics"][name] for name in INTERVAL_METRICS]
        points[label] = np.array([metric["iqm"] for metric in metrics])
        intervals[label] = np.array([metric["ci95"] for metric in metrics]).T
    labels = list(points)[::-1]  # the first arm on top
    fig, axes = plot_utils.plot_interval_estimates(
        points, intervals, list(INTERVAL_METRICS.values()), algorithms=labels,
        color_palette=_palette(len(labels)),
        xlabel="IQM over seeds, 95% CI (label: seeds circled / seeds)",
        subfigure_width=3.4, row_height=0.4, xlabel_y_coordinate=-0.02 - 0.6 / len(labels),
    )
    for ax in np.atleast_1d(axes):
        ax.title.set_fontsize("medium")
        ax.tick_params(labelsize="small")
    np.atleast_1d(axes)[0].set_yticklabels(labels, fontsize="small")
    for text in fig.texts:
        text.set_fontsize("small")
    return _save(fig, path)


def profile_figure(rows: list[dict[str, Any]], arms: list[str], path: Path, reps: int) -> Path:
    """Fraction of each arm's seeds with a final radius error below tau."""
    from rliable import plot_utils

    from circle_agent.reporting.statistics import performance_profiles

    errors = {
        arm: np.array([row["final_radius_error"] for row in rows if row["arm"] == arm])
        for arm in arms
    }
    errors = {arm: values for arm, values in errors.items() if values.size}
    top = max(float(values.max()) for values in errors.values())
    taus = np.linspace(0.0, max(top, 1e-3) * 1.05, 41)
    profiles, bands = performance_profiles(errors, taus, lower_is_better=True, reps=reps)
    fig, ax = plt.subplots(figsize=(6, 3.8))
    plot_utils.plot_performance_profiles(
        profiles, taus, performance_profile_cis=bands, ax=ax,
        color_palette=_palette(len(profiles)),
        xlabel=r"final radius error $\tau$ (m)",
        ylabel=r"fraction of seeds with error $< \tau$", labelsize="medium",
        ticklabelsize="small",
    )
    ax.legend(fontsize="x-small", loc="lower right")
    return _save(fig, path)


def radius_error_curves(
    jobs: dict[str, list[Job]], grid_points: int = GRID_POINTS
) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """``(frames, {arm: (seeds, points)})``: each seed's ``eval/radius_error``
    interpolated onto one grid of frames shared by all arms."""
    series = {
        arm: [read_series(job.path, {"eval/radius_error"})["eval/radius_error"] for job in arm_jobs]
        for arm, arm_jobs in jobs.items()
    }
    series = {arm: [s for s in runs if s] for arm, runs in series.items()}
    series = {arm: runs for arm, runs in series.items() if runs}
    every = [run for runs in series.values() for run in runs]
    if not every:
        return np.array([]), {}
    start = max(run[0][0] for run in every)
    end = max(run[-1][0] for run in every)
    frames = np.unique(np.linspace(start, end, grid_points).round())
    curves = {
        arm: np.stack([np.interp(frames, *np.array(run).T) for run in runs])
        for arm, runs in series.items()
    }
    return frames, curves


def curves_figure(jobs: dict[str, list[Job]], path: Path, reps: int) -> Path | None:
    from rliable import plot_utils

    from circle_agent.reporting.statistics import iqm_curves

    frames, curves = radius_error_curves(jobs)
    if not curves:
        return None
    points, bands = iqm_curves(curves, reps=reps)
    fig, ax = plt.subplots(figsize=(6, 3.8))
    plot_utils.plot_sample_efficiency_curve(
        frames, points, bands, algorithms=list(curves), ax=ax, xlabel="frames",
        color_palette=_palette(len(curves)),
        ylabel="IQM radius error (m)", labelsize="medium", ticklabelsize="small",
        marker="." if len(frames) > 1 else "o", linewidth=1.5,
    )
    ax.legend(fontsize="x-small", loc="upper right")
    return _save(fig, path)


def draw_figures(
    study_dir: Path,
    summary: dict[str, Any],
    rows: list[dict[str, Any]],
    jobs: dict[str, list[Job]],
    reps: int,
) -> list[Path]:
    """Every figure of the study that its finished jobs allow; returns their paths."""
    folder = study_dir / FIGURES
    folder.mkdir(parents=True, exist_ok=True)
    drawn = [interval_figure(summary, folder / "intervals.png")]
    if rows:
        arms = [arm for arm in summary["arms"] if summary["arms"][arm]["n"]]
        drawn.append(profile_figure(rows, arms, folder / "profile_radius_error.png", reps))
    drawn.append(curves_figure(jobs, folder / "radius_error_curves.png", reps))
    return [path for path in drawn if path is not None]
