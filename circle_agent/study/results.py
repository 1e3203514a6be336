"""A study's ``results.csv`` (one row per arm x seed) and ``summary.json`` (the statistics).

Columns of ``results.csv``:

- ``circled``: the run circled in an evaluation within its budget;
- ``frames_to_circling``, ``wall_s_to_circling``: frames and wall-clock seconds
  (start-up included) at the first circling evaluation; empty when censored;
- ``episodes_to_circling``: episodes per robot at the first circling
  evaluation, the run's ``first_circling_episodes`` (every finished episode of
  all ``env.num_robots`` robots divided by ``env.num_robots``: with 32 robots,
  2 episodes per robot are 64 finished episodes), the number the dashboard shows;
- ``final_radius_error``, ``final_center_offset``: the last evaluation (m);
- ``circling_rate``: share of evaluations from the first circling one on
  that circle; empty if the run never circled;
- ``circling_rate_after_first``: share of the evaluations *after* the first circling one
  that still circle; empty if the run never circled or that was its last evaluation;
- ``best_radius_error``, ``best_center_offset``: the run's best evaluation (circling
  before not circling, then the lowest radius error), read from its ``scalars.csv``;
- ``frames_to_precise``: frames at the first evaluation that circles with a radius error
  of at most ``precise_max_radius_error`` (``eval.precise_max_radius_error``); both empty
  for a run that stops at its first circling evaluation (``train.stop_when``), whose
  later precision is unknown; censored at the budget like the frames to circling;
- ``final_over_oracle``: ``final_radius_error`` over the oracle's on the default task
  (``reporting.study_tables.ORACLE_RADIUS_ERROR``);
- ``budget_frames``, ``wall_s``, ``episodes``: the run's budget, its wall time
  and its episodes per robot at the end (the censoring values);
- ``held_out_circling``: how many of the goals of ``goal.held_out`` inside the
  training range the final policy circles (empty without held-out goals);
  ``held_out_goals``: each goal and whether it circles it
  (``R1.5_c0_0=1;R2.5_c2_-2=0;outside_R5.5_c0_0=0;...``, ``outside_``: a goal
  outside the training range, extrapolation);
  ``held_out_radius_error``: the mean of the final policy's radius errors about
  the held-out circles (m);
- ``config_digest``: a hash of the config the job ran with (its
  ``.hydra/config.yaml``; seed, neutral and null keys aside), so that a
  later ``study.reuse=`` of this file takes a row only for a job that composes
  to that config (of its own arm, or an identical job of another arm or study).

Censoring: a seed that never circled has no time to circling; it is known only
to be above what the run spent. It is not dropped: for the IQM, its CI and the
probability of improvement it counts at the budget (frames), at the run's
wall time (seconds) and at its final episodes per robot (episodes). These are
lower bounds of the true values, so an arm's IQM is optimistic when some of its
seeds failed; the success rate beside it says how many did.
"""

from __future__ import annotations

import csv
import json
import os
import sys
from pathlib import Path
from typing import Any

import numpy as np

from circle_agent.study.jobs import (
    Job,
    budget_frames,
    config_digest,
    num_robots,
    read_series,
    stops_at_success,
)
from circle_agent.study.spec import Study, StudyError
from circle_agent.tasks.base import inside_training_range as inside

COLUMNS = [
    "arm", "seed", "circled", "frames_to_circling", "wall_s_to_circling",
    "episodes_to_circling", "final_radius_error", "final_center_offset", "circling_rate",
    "circling_rate_after_first", "best_radius_error", "best_center_offset", "frames_to_precise",
    "precise_max_radius_error", "final_over_oracle", "budget_frames", "wall_s", "episodes",
    "held_out_circling", "held_out_goals", "held_out_radius_error", "config_digest",
]
CONVERGENCE_COLUMNS = [
    "circling_rate_after_first", "best_radius_error", "best_center_offset", "frames_to_precise",
    "precise_max_radius_error", "final_over_oracle",
]
"""Columns that results files written before them lack (read back as empty)."""
EVAL_SERIES = ("eval/circling", "eval/radius_error", "eval/center_offset")
CENSORED = {
    "frames_to_circling": "budget_frames",
    "wall_s_to_circling": "wall_s",
    "episodes_to_circling": "episodes",
}
"""Time-to-circling metrics and the column each is censored at."""
COMPLETE = ["final_radius_error", "final_center_offset"]
LOWER_IS_BETTER = ["frames_to_circling", "episodes_to_circling", "final_radius_error"]
"""Metrics compared with the reference arm by the probability of improvement."""
CENSORING_NOTE = (
    "A seed that never circled within its budget is censored: its frames, wall seconds and "
    "episodes to circling count at the budget, its run's wall time and its final episodes per "
    "robot. These are lower bounds, so the IQM of an arm with failures is optimistic; read it "
    "with the success rate. No seed is dropped. circling_rate is over the seeds that circled."
)
STOP_NOTE = (
    "Runs stop at their first circling evaluation (train.stop_when): for a seed that circled, "
    "the final radius error and centre offset are those of that evaluation (0.25 m or less "
    "by the circling test) and its circling_rate is 1."
)
EPISODES_NOTE = (
    "episodes_to_circling: episodes per robot, the run's finished episodes of all robots "
    "at the first circling evaluation divided by env.num_robots (first_circling_episodes)."
)


def _episodes_to_circling(job: Job, frames: int) -> float | None:
    """The run's ``first_circling_episodes``; for runs written before the trainer kept
    it, the same count from the last ``train/episodes`` log at or before ``frames``."""
    recorded = job.summary.get("first_circling_episodes")
    if recorded is not None:
        return float(recorded)
    logged = read_series(job.path, {"train/episodes"})["train/episodes"]
    before = [value for step, value in logged if step <= frames]
    if not before:
        print(f"warning: {job.path}: no first_circling_episodes and no train/episodes",
              file=sys.stderr)
        return None
    return before[-1] / num_robots(job)


def convergence_columns(job: Job, precise_max_radius_error: float) -> dict[str, Any]:
    """The convergence columns of a finished job, from its evaluations in ``scalars.csv``
    (empty where the file has none); a precise circle is one of at most
    ``precise_max_radius_error`` metres (the study's ``eval.precise_max_radius_error``)."""
    from circle_agent.reporting.study_tables import ORACLE_RADIUS_ERROR

    series = read_series(job.path, set(EVAL_SERIES))
    by_step: dict[int, dict[str, float]] = {}
    for name, points in series.items():
        for step, value in points:
            by_step.setdefault(step, {})[name] = value
    evaluations = [
        (step, bool(values["eval/circling"]), values["eval/radius_error"],
         values["eval/center_offset"])
        for step, values in sorted(by_step.items())
        if len(values) == len(EVAL_SERIES)
    ]
    final = float(job.summary["final_eval"]["radius_error"])
    columns: dict[str, Any] = dict.fromkeys(CONVERGENCE_COLUMNS)
    columns["final_over_oracle"] = final / ORACLE_RADIUS_ERROR
    if not evaluations:
        return columns
    circling = [index for index, evaluation in enumerate(evaluations) if evaluation[1]]
    if circling and circling[0] + 1 < len(evaluations):
        after = evaluations[circling[0] + 1:]
        columns["circling_rate_after_first"] = sum(e[1] for e in after) / len(after)
    _, _, error, offset = max(evaluations, key=lambda e: (e[1], -e[2]))
    columns["best_radius_error"], columns["best_center_offset"] = error, offset
    if not stops_at_success(job):
        threshold = columns["precise_max_radius_error"] = float(precise_max_radius_error)
        precise = [step for step, won, error, _ in evaluations if won and error <= threshold]
        columns["frames_to_precise"] = precise[0] if precise else None
    return columns


def result_row(
    arm: str, seed: int, job: Job, precise_max_radius_error: float = 0.02
) -> dict[str, Any]:
    """The ``results.csv`` row of a finished job."""
    summary = job.summary
    first = summary["first_circling_frames"]
    circled = first is not None
    final = summary["final_eval"]
    return {
        "arm": arm,
        "seed": seed,
        "circled": circled,
        "frames_to_circling": first,
        "wall_s_to_circling": summary["first_circling_wall_time_s"] if circled else None,
        "episodes_to_circling": _episodes_to_circling(job, first) if circled else None,
        "final_radius_error": float(final["radius_error"]),
        "final_center_offset": float(final["center_offset"]),
        "circling_rate": float(summary["circling_rate"]) if circled else None,
        **convergence_columns(job, precise_max_radius_error),
        "budget_frames": budget_frames(job),
        "wall_s": float(summary["wall_time_s"]),
        "episodes": summary["episodes"] / num_robots(job),
        **_held_out_columns(summary.get("held_out")),
        "config_digest": config_digest(job.config),
    }


def _held_out_columns(held_out: dict[str, dict[str, Any]] | None) -> dict[str, Any]:
    """The held-out columns of a run's ``summary.json["held_out"]`` (``None`` without)."""
    if not held_out:
        return dict.fromkeys(["held_out_circling", "held_out_goals", "held_out_radius_error"])
    circled = {name: bool(metrics["circling"]) for name, metrics in held_out.items()}
    errors = [float(metrics["radius_error"]) for metrics in held_out.values()]
    return {
        "held_out_circling": sum(won for name, won in circled.items() if inside(name)),
        "held_out_goals": ";".join(f"{name}={int(won)}" for name, won in circled.items()),
        "held_out_radius_error": float(np.mean(errors)),
    }


def held_out_circled(row: dict[str, Any]) -> dict[str, bool]:
    """``{goal: circled}`` of a row's ``held_out_goals`` (empty without held-out goals)."""
    pairs = (item.rpartition("=") for item in (row["held_out_goals"] or "").split(";") if item)
    return {name: won == "1" for name, _, won in pairs}


def _held_out_summary(rows: list[dict[str, Any]], reps: int) -> dict | None:
    """Per held-out goal the share of seeds whose final policy circles it, the share
    circling all goals but at most one, and the IQM of the mean radius error about
    them; ``None`` unless every seed was evaluated on the same held-out goals."""
    from circle_agent.reporting import statistics

    circled = [held_out_circled(row) for row in rows]
    goals = list(circled[0]) if circled else []
    if not goals or any(list(seed) != goals for seed in circled):
        return None

    def rate(successes: list[bool]) -> dict[str, Any]:
        estimate = statistics.success_rate(np.array(successes))
        return {**estimate.as_dict(), "successes": sum(successes)}

    trained = [goal for goal in goals if inside(goal)]
    error = statistics.iqm_estimates(
        {"e": np.array([row["held_out_radius_error"] for row in rows], float)}, reps=reps
    )["e"]
    return {
        "goals": {goal: rate([seed[goal] for seed in circled]) for goal in goals},
        "all_but_one": rate([
            sum(won for goal, won in seed.items() if inside(goal)) >= len(trained) - 1
            for seed in circled
        ]),
        "inside": len(trained),
        "radius_error": {"iqm": error.value, "ci95": [error.low, error.high], "n": len(rows)},
    }


def write_atomically(path: Path, text: str) -> None:
    """Write ``text`` to a temporary file beside ``path`` and rename it over ``path``."""
    staging = path.with_name(f".{path.name}.tmp")
    staging.write_text(text)
    os.replace(staging, path)


def results_csv(rows: list[dict[str, Any]]) -> str:
    from io import StringIO

    out = StringIO()
    writer = csv.DictWriter(out, COLUMNS, lineterminator="\n")
    writer.writeheader()
    for row in rows:
        writer.writerow({key: "" if row.get(key) is None else row[key] for key in COLUMNS})
    return out.getvalue()


INTEGERS = {
    "seed", "frames_to_circling", "frames_to_precise", "budget_frames", "held_out_circling"
}
TEXT = {"arm", "held_out_goals", "config_digest"}


def _cell(column: str, text: str, where: str) -> Any:
    if text == "":
        return None
    if column in TEXT:
        return text
    if column == "circled":
        if text not in ("True", "False"):
            raise StudyError(f"study.reuse: {where}: circled is {text!r}, not True or False")
        return text == "True"
    try:
        return int(text) if column in INTEGERS else float(text)
    except ValueError:
        raise StudyError(f"study.reuse: {where}: {column} is {text!r}, not a number") from None


def read_kept_rows(path: Path) -> list[dict[str, Any]]:
    """The rows of a ``results.csv`` written by an earlier run of a study (``study.reuse``),
    typed as :func:`result_row` makes them."""
    try:
        with path.open(newline="") as file:
            reader = csv.DictReader(file)
            present = set(reader.fieldnames or [])
            missing = [c for c in COLUMNS if c not in present and c not in CONVERGENCE_COLUMNS]
            if missing:
                raise StudyError(f"study.reuse: {path} has no column {missing[0]!r}")
            rows = []
            for line, raw in enumerate(reader, start=2):
                where = f"{path}:{line}"
                row = {column: _cell(column, raw.get(column) or "", where) for column in COLUMNS}
                if row["arm"] is None or row["seed"] is None or not row["config_digest"]:
                    raise StudyError(f"study.reuse: {where}: arm, seed or config_digest empty")
                rows.append(row)
    except OSError as error:
        raise StudyError(f"study.reuse: cannot read {path} ({error.strerror})") from None
    except (csv.Error, UnicodeDecodeError) as error:
        raise StudyError(f"study.reuse: {path}: {error}") from None
    return rows


def censored(rows: list[dict[str, Any]], metric: str) -> np.ndarray:
    """Per-seed values of a time-to-circling metric, a failed seed at its censoring value
    (as is a circled seed whose value could not be read: its ``scalars.csv`` is gone);
    ``frames_to_precise`` at the budget."""
    column = CENSORED.get(metric, "budget_frames")
    return np.array(
        [row[column] if row.get(metric) is None else row[metric] for row in rows], dtype=float
    )


METRE_DECIMALS = 6
"""Distances (m) are compared at a micrometre: two seeds whose policies drive the same path
tie instead of differing in float noise."""


def arm_scores(rows: list[dict[str, Any]]) -> dict[str, np.ndarray]:
    """Every seed's score of each metric that has one for every seed (distances rounded
    to ``METRE_DECIMALS``)."""
    scores = {metric: censored(rows, metric) for metric in CENSORED}
    scores.update(
        {
            metric: np.round(np.array([row[metric] for row in rows], float), METRE_DECIMALS)
            for metric in COMPLETE
        }
    )
    return scores


def _arm_summary(rows: list[dict[str, Any]], reps: int) -> dict[str, Any]:
    from circle_agent.reporting import statistics

    if not rows:
        return {"n": 0, "success_rate": None, "metrics": {}}
    success = statistics.success_rate(np.array([row["circled"] for row in rows]))
    estimates = statistics.iqm_estimates(arm_scores(rows), reps=reps)
    metrics = {}
    for metric, estimate in estimates.items():
        entry = {"iqm": estimate.value, "ci95": [estimate.low, estimate.high], "n": len(rows)}
        if metric in CENSORED:
            entry["censored"] = sum(not row["circled"] for row in rows)
        metrics[metric] = entry
    rates = [row["circling_rate"] for row in rows if row["circled"]]
    if rates:
        rate = statistics.iqm_estimates({"circling_rate": np.array(rates)}, reps=reps)
        rate = rate["circling_rate"]
        metrics["circling_rate"] = {"iqm": rate.value, "ci95": [rate.low, rate.high],
                                    "n": len(rates)}
    else:
        metrics["circling_rate"] = None
    metrics.update(_convergence_summary(rows, reps))
    summary = {
        "n": len(rows),
        "success_rate": {**success.as_dict(), "successes": sum(row["circled"] for row in rows)},
        "metrics": metrics,
    }
    held_out = _held_out_summary(rows, reps)
    if held_out is not None:
        summary["held_out"] = held_out
    return summary


def _convergence_summary(rows: list[dict[str, Any]], reps: int) -> dict[str, Any]:
    """IQM [95% CI] of the convergence columns that every seed of the arm has (none for
    rows kept from before them); ``frames_to_precise`` censored at the budget, where
    every seed ran its whole budget at one threshold; ``circling_rate_after_first`` over
    the seeds that have one, with its minimum."""
    from circle_agent.reporting import statistics

    def entry(values: list[float], **extra: Any) -> dict[str, Any]:
        estimate = statistics.iqm_estimates({"m": np.array(values, float)}, reps=reps)["m"]
        return {"iqm": estimate.value, "ci95": [estimate.low, estimate.high],
                "n": len(values), **extra}

    metrics: dict[str, Any] = {}
    for column in ("best_radius_error", "best_center_offset", "final_over_oracle"):
        if all(row.get(column) is not None for row in rows):
            metrics[column] = entry([row[column] for row in rows])
    thresholds = {row.get("precise_max_radius_error") for row in rows}
    if len(thresholds) == 1 and None not in thresholds:
        metrics["frames_to_precise"] = entry(
            list(censored(rows, "frames_to_precise")),
            censored=sum(row.get("frames_to_precise") is None for row in rows),
            precise_max_radius_error=thresholds.pop(),
        )
    rates = [rate for row in rows if (rate := row.get("circling_rate_after_first")) is not None]
    if rates:
        metrics["circling_rate_after_first"] = entry(rates, min=min(rates))
    return metrics


def _improvements(study: Study, by_arm: dict[str, list[dict]], reps: int) -> dict[str, Any]:
    """P(arm better than the reference) per metric; better is lower for all of them."""
    from circle_agent.reporting import statistics

    reference = by_arm.get(study.reference) or []
    if not reference:
        return {}
    reference_scores = arm_scores(reference)
    result = {metric: {} for metric in LOWER_IS_BETTER}
    for arm, rows in by_arm.items():
        if arm == study.reference or not rows:
            continue
        scores = arm_scores(rows)
        estimates = statistics.improvement_estimates(
            {metric: scores[metric] for metric in LOWER_IS_BETTER},
            {metric: reference_scores[metric] for metric in LOWER_IS_BETTER},
            lower_is_better=True, reps=reps,
        )
        for metric, estimate in estimates.items():
            result[metric][arm] = estimate.as_dict()
    return result


def summarise(
    study: Study,
    study_dir: Path,
    rows: list[dict[str, Any]],
    missing: dict[str, list[int]],
    reps: int,
    stops_at_success: bool = False,
) -> dict[str, Any]:
    """``summary.json``'s content: per arm the IQM [95% CI] of each metric, the success
    rate [95% CI] and the seeds; the probability of improvement over the reference."""
    from circle_agent.reporting.statistics import CONFIDENCE

    by_arm = {arm.name: [row for row in rows if row["arm"] == arm.name] for arm in study.arms}
    arms = {}
    for arm in study.arms:
        arm_rows = by_arm[arm.name]
        arms[arm.name] = {
            "overrides": list(arm.overrides),
            "seeds": [row["seed"] for row in arm_rows],
            "missing_seeds": missing.get(arm.name, []),
            **_arm_summary(arm_rows, reps),
        }
    return {
        "study": study.name,
        "study_dir": str(study_dir),
        "reference": study.reference,
        "confidence": CONFIDENCE,
        "bootstrap": {
            "reps": reps,
            "method": "percentile",
            "resampling": "rliable's bootstrap over the seeds of an arm (one task)",
        },
        "success_rate_interval": "Wilson score",
        "censoring": CENSORING_NOTE,
        "episodes": EPISODES_NOTE,
        **({"stop_when": STOP_NOTE} if stops_at_success else {}),
        "arms": arms,
        "probability_of_improvement": {
            "meaning": (
                f"P(a seed of the arm scores lower than a seed of {study.reference}), "
                "ties counted half; censored values as above"
            ),
            **_improvements(study, by_arm, reps),
        },
    }


def write_outputs(study_dir: Path, rows: list[dict[str, Any]], summary: dict[str, Any]) -> Path:
    """Write ``results.csv`` and ``summary.json`` into ``study_dir``; returns the latter."""
    write_atomically(study_dir / "results.csv", results_csv(rows))
    path = study_dir / "summary.json"
    write_atomically(path, json.dumps(summary, indent=2) + "\n")
    return path
