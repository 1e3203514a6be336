"""``python -m circle_agent.report PATH``: the offline dashboard of a run or a sweep
(``reporting/dashboard.py`` writes it)."""

from __future__ import annotations

import sys
from pathlib import Path

from circle_agent.reporting.dashboard import write_report
from circle_agent.run.help import command_parser

__all__ = ["main"]


def _parser():
    parser = command_parser(
        "python -m circle_agent.report",
        "The offline dashboard of a run dir or a sweep dir: writes PATH/report/report.html\n"
        "(learning curves per group of overrides, the final evaluations, trajectories, the\n"
        "wandb sync commands) and prints its path. A damaged job file is named and skipped.",
        [
            "python -m circle_agent.report outputs/multirun/2026-12-12/10-00-00   # a sweep",
            "python -m circle_agent.report outputs/multirun           # every sweep below it",
            "python -m circle_agent.report outputs/2026-12-12/10-00-00   # one run",
        ],
    )
    parser.add_argument("path", metavar="RUN_OR_SWEEP_DIR", help="a run dir or a sweep dir")
    return parser


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(sys.argv[1:] if argv is None else argv)
    path = Path(args.path).expanduser()
    try:
        report = write_report(path)
    except (FileNotFoundError, NotADirectoryError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    print(report)
    return 0


if __name__ == "__main__":
    sys.exit(main())
