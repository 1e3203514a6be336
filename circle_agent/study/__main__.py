"""Run a named study: ``python -m circle_agent.study STUDY [study.KEY=VALUE] [OVERRIDE ...]``.

``STUDY`` is ``conf/study/<STUDY>.yaml`` (arms x seeds, see
``circle_agent.study.spec``). Options: ``study.dir=PATH`` (default
``outputs/studies/<STUDY>``), ``study.seeds=N`` (at most N seeds per arm),
``study.seed_set=confirmation`` (seeds 100, 101, ... instead of 0, 1, ...),
``study.arms=[a,b]`` (only these arms), ``study.reference=ARM`` (compare the
arms with this one, not the file's ``reference``), ``study.reps=N`` (bootstrap
replications, default 10,000), ``study.launch=false`` (only read the finished
jobs back), ``study.reuse=CSV`` or ``[CSV,...]`` (the ``results.csv`` of
earlier runs, e.g. kept under ``docs/results/``: a seed with a row there made with
the config its arm composes to now, for this arm or an identical job of another
study, and no finished job dir here is not run again and its row counts). Every
other override goes to every training job, e.g. ``collector.total_frames=2000``
for a smoke run, ``hydra/launcher=joblib`` to run an arm's seeds in parallel.

The study dir gets ``results.csv``, ``summary.json`` and ``figures/``; the
last line printed is the path of ``summary.json``. Run the same command again
after an interruption: finished jobs are skipped. Exit code 0, 1 when a job
failed (the outputs hold the others), 2 for a bad study file or command
line, 128 + N when stopped by signal N.
"""

from __future__ import annotations

import sys
from pathlib import Path

from circle_agent.run.help import plain
from circle_agent.study.jobs import DAMAGED, stops_at_success
from circle_agent.study.runner import ArmPlan, Interrupted, run_study
from circle_agent.study.spec import Options, Study, StudyError, available_studies, load_study
from circle_agent.study.spec import parse_command_line as parse_options


def collect(plans: list[ArmPlan]) -> tuple[list[dict], dict[str, list[int]], dict[str, list]]:
    """The rows of the finished jobs and of the kept rows (``study.reuse``), the seeds
    with neither, and the finished jobs per arm."""
    from circle_agent.study.results import result_row

    rows, missing, jobs = [], {}, {}
    for plan in plans:
        jobs[plan.arm.name] = []
        for seed, job in plan.jobs.items():
            if job.finished:
                precise = plan.composed["eval"]["precise_max_radius_error"]
                rows.append(result_row(plan.arm.name, seed, job, precise))
                jobs[plan.arm.name].append(job)
                continue
            if seed in plan.kept:
                rows.append(plan.kept[seed])
                continue
            missing.setdefault(plan.arm.name, []).append(seed)
            if job.state == DAMAGED:
                print(f"damaged job dir {job.path}: {job.reason}; left out", file=sys.stderr)
    return rows, missing, jobs


def report(study: Study, options: Options, plans: list[ArmPlan]) -> Path:
    """Write results.csv, summary.json and the figures; returns summary.json's path."""
    from circle_agent.study.figures import draw_figures
    from circle_agent.study.results import summarise, write_outputs

    rows, missing, jobs = collect(plans)
    options.dir.mkdir(parents=True, exist_ok=True)
    print(f"statistics of {len(rows)} finished job(s) ({options.reps} bootstrap reps) ...",
          flush=True)
    stops = any(stops_at_success(job) for arm_jobs in jobs.values() for job in arm_jobs) or any(
        str(plan.composed["train"]["stop_when"]) != "never" for plan in plans if plan.kept
    )
    summary = summarise(study, options.dir, rows, missing, options.reps, stops)
    path = write_outputs(options.dir, rows, summary)
    for figure in draw_figures(options.dir, summary, rows, jobs, options.reps):
        print(f"figure: {figure}")
    return path


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if args and args[0] in ("-h", "--help"):
        print("usage: python -m circle_agent.study STUDY [study.KEY=VALUE] [OVERRIDE ...]\n")
        print(plain(__doc__))
        print(f"studies: {available_studies()}\n\nexamples:")
        print("  python -m circle_agent.study ablation")
        print("  python -m circle_agent.study ablation study.seeds=2 collector.total_frames=2000")
        print("  python -m circle_agent.study exploration study.launch=false")
        return 0
    if not args or "=" in args[0] or args[0].startswith("-"):
        print(f"error: usage: python -m circle_agent.study STUDY [OVERRIDE ...] "
              f"(studies: {available_studies()})", file=sys.stderr)
        return 2
    try:
        study, options = parse_options(load_study(args[0]), args[1:])
        plans, failed = run_study(study, options)
        path = report(study, options, plans)
    except StudyError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    except Interrupted as stop:
        print(f"study stopped by {stop}; run the same command again to continue",
              file=sys.stderr)
        return 128 + stop.signum
    if failed:
        names = ", ".join(f"{arm} seeds {','.join(map(str, s))}" for arm, s in failed.items())
        print(f"failed: {names}", file=sys.stderr)
    print(path)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
