"""The robustness table of a study's final policies, arm by arm, with intervals.

``python -m circle_agent.study.robustness ARM=DIR [ARM=DIR ...] [oracle=true] [csv=PATH]
[reps=N]``

Each ``DIR`` holds an arm's job dirs (``seed<k>/``, as ``python -m circle_agent.study``
writes them). The policy each job saved last (``checkpoints/latest.pt``: the evaluation
at the budget's end, the averaged network with ``optim.ema``) drives the unperturbed
evaluation and every perturbation of ``python -m circle_agent.evaluate robustness=true``
(``run/robustness.py``). One row per arm, seed, perturbation and strength goes to the
CSV (default ``robustness.csv`` beside the first arm's dir); rows already there are not
computed again, so an interrupted run goes on, and an arm whose job dirs are gone is read
back from its rows (a kept CSV gives its table again without a run). The table printed
gives per arm the seeds that circle, with their Wilson interval, and the IQM radius error
(the 25% trimmed mean) with its 95% bootstrap interval (``reps`` draws, default 10,000).
``oracle=true`` adds the arm ``oracle``: the task's hand-written controller on the default
config's task, one rollout per setting (seed 0), since it is deterministic and every
setting draws its noise from one seed for every policy.
"""

from __future__ import annotations

import csv
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

COLUMNS = ("arm", "seed", "perturbation", "strength", "circling", "radius_error",
           "center_offset")
CHECKPOINT = Path("checkpoints") / "latest.pt"


def job_dirs(arm_dir: Path) -> dict[int, Path]:
    """The arm's job dirs with a final checkpoint, by seed."""
    jobs = {}
    for path in sorted(arm_dir.glob("seed*")):
        if path.name[4:].isdigit() and (path / CHECKPOINT).is_file():
            jobs[int(path.name[4:])] = path
    return jobs


def read_rows(path: Path) -> list[dict[str, Any]]:
    if not path.is_file():
        return []
    with path.open(newline="") as file:
        return [
            {**row, "seed": int(row["seed"]), "circling": row["circling"] == "True",
             "radius_error": float(row["radius_error"]),
             "center_offset": float(row["center_offset"])}
            for row in csv.DictReader(file)
        ]


def policy_rows(arm: str, seed: int, job: Path) -> list[dict[str, Any]]:
    """The robustness rows of one job's final policy."""
    from circle_agent.run.checkpoint_reader import load_policy
    from circle_agent.run.robustness import robustness_rows
    from circle_agent.tasks.registry import make_task

    policy, cfg = load_policy(job / CHECKPOINT)
    rows = robustness_rows(make_task(cfg), policy, with_oracle=False)
    return [
        {"arm": arm, "seed": seed, "perturbation": row["perturbation"],
         "strength": row["strength"], **row["policy"]}
        for row in rows
    ]


ORACLE = "oracle"


def oracle_rows() -> list[dict[str, Any]]:
    """The robustness rows of the task's oracle on the default config's task (arm
    ``oracle``, seed 0)."""
    from circle_agent.dqn.network import oracle_actor
    from circle_agent.run.evaluate_cli import compose_config
    from circle_agent.run.robustness import robustness_rows
    from circle_agent.tasks.registry import make_task

    task = make_task(compose_config([]))
    rows = robustness_rows(task, oracle_actor(task), with_oracle=False)
    return [
        {"arm": ORACLE, "seed": 0, "perturbation": row["perturbation"],
         "strength": row["strength"], **row["policy"]}
        for row in rows
    ]


def write_rows(path: Path, rows: list[dict[str, Any]]) -> None:
    staging = path.with_suffix(".csv.tmp")
    with staging.open("w", newline="") as file:
        writer = csv.DictWriter(file, COLUMNS, lineterminator="\n")
        writer.writeheader()
        writer.writerows(rows)
    staging.replace(path)


def table(rows: list[dict[str, Any]], arms: list[str], reps: int) -> str:
    """Per perturbation and strength (in the rows' order) and arm: seeds circling [Wilson
    95%] and the IQM radius error (m) [95% bootstrap CI]; the oracle's one rollout shows
    whether it circles and its radius error."""
    import numpy as np

    from circle_agent.reporting.statistics import iqm_estimates, success_rate

    levels = list(dict.fromkeys((row["perturbation"], row["strength"]) for row in rows))
    header = ["perturbation", "strength"]
    for arm in arms:
        header += [f"`{arm}` circling", f"`{arm}` radius error (m)"]
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for perturbation, strength in levels:
        cells = [perturbation, strength]
        for arm in arms:
            own = [row for row in rows if row["arm"] == arm
                   and (row["perturbation"], row["strength"]) == (perturbation, strength)]
            if not own:
                cells += ["-", "-"]
                continue
            if arm == ORACLE:
                cells += ["yes" if own[0]["circling"] else "no",
                          f"{own[0]['radius_error']:.4f}"]
                continue
            circled = success_rate(np.array([row["circling"] for row in own]))
            errors = np.array([round(row["radius_error"], 6) for row in own])
            error = iqm_estimates({"e": errors}, reps=reps)["e"]
            cells += [
                f"{sum(row['circling'] for row in own)}/{len(own)} "
                f"[{circled.low:.2f}, {circled.high:.2f}]",
                f"{error.value:.3f} [{error.low:.3f}, {error.high:.3f}]",
            ]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


@dataclass(frozen=True)
class Command:
    """The command line's arms (name -> job dirs), the CSV of rows, the bootstrap draws and
    whether the oracle's arm is in the table."""

    arms: dict[str, Path]
    csv: Path
    reps: int
    with_oracle: bool

    @property
    def names(self) -> list[str]:
        """The table's arms, in the command's order, the oracle last."""
        return [*self.arms, *([ORACLE] if self.with_oracle else [])]


def parse_command(args: list[str]) -> Command:
    """``ARM=DIR ... [oracle=true] [csv=PATH] [reps=N]``; :class:`ValueError` names the
    argument it cannot take."""
    options, arms = {}, {}
    for arg in args:
        key, sep, value = arg.partition("=")
        if not sep or not value:
            raise ValueError(f"{arg!r}: expected ARM=DIR, oracle=true, csv=PATH or reps=N")
        if key in ("csv", "reps", ORACLE):
            options[key] = value
        else:
            arms[key] = Path(value)
    if not arms:
        raise ValueError("name at least one ARM=DIR (an arm's job dirs, seed<k>/)")
    with_oracle = options.get(ORACLE, "false")
    if with_oracle not in ("true", "false"):
        raise ValueError(f"oracle={with_oracle}: expected true or false")
    reps = options.get("reps", "10000")
    if not reps.isdigit() or int(reps) < 1:
        raise ValueError(f"reps={reps}: expected a positive integer")
    csv_path = Path(options.get("csv", next(iter(arms.values())).parent / "robustness.csv"))
    return Command(arms, csv_path, int(reps), with_oracle == "true")


def main(argv: list[str] | None = None) -> int:
    from circle_agent.run.help import plain

    args = sys.argv[1:] if argv is None else argv
    if any(arg in ("-h", "--help") for arg in args):
        print("usage: python -m circle_agent.study.robustness ARM=DIR [ARM=DIR ...] "
              "[oracle=true] [csv=PATH] [reps=N]\n")
        print(plain(__doc__.split("\n\n", 2)[2].strip()))
        return 0
    try:
        command = parse_command(args)
    except ValueError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    arms, out = command.arms, command.csv
    rows = read_rows(out)
    done = {(row["arm"], row["seed"]) for row in rows}
    for arm, path in arms.items():
        if not job_dirs(path) and not any(name == arm for name, _ in done):
            print(f"error: {arm}={path}: no seed<k>/{CHECKPOINT} there, and no rows of "
                  f"{arm} in {out}", file=sys.stderr)
            return 2
    for arm, path in arms.items():
        for seed, job in job_dirs(path).items():
            if (arm, seed) in done:
                continue
            print(f"{arm} seed {seed}: {job / CHECKPOINT}", file=sys.stderr, flush=True)
            rows += policy_rows(arm, seed, job)
            write_rows(out, rows)
    if command.with_oracle and not any(row["arm"] == ORACLE for row in rows):
        print("oracle: the task's hand-written controller", file=sys.stderr, flush=True)
        rows += oracle_rows()
        write_rows(out, rows)
    print(table(rows, command.names, command.reps))
    print(f"rows: {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
