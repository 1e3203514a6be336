"""``python -m circle_agent.study.markdown STUDY_DIR [oracle=M]``: a study's table for README.

Prints one Markdown table of the study dir's ``summary.json`` (run or rerun
the study first): per arm its overrides, seeds, circling seeds with their
Wilson interval, and the IQM [95% CI] of frames and episodes per robot to the
first circling evaluation, of the final radius error and of the centre
offset, then the arm's radius error over the oracle's (``oracle=M``, metres;
default: the oracle's error measured by ``python -m circle_agent.evaluate
policy=oracle``, passed in so that this command builds nothing) and the
probability that a seed of the arm circles in fewer frames than a seed of
the reference arm. Where the arms were evaluated on held-out goals
(``goal.held_out``), a second table gives, per arm, the seeds whose final
policy circles each goal and all goals but one, and the held-out radius error.
The tables in README are this command's output.

Example: python -m circle_agent.study.markdown outputs/studies/ablation oracle=0.00138
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

ORACLE_RADIUS_ERROR = 0.00138
"""m: ``python -m circle_agent.evaluate policy=oracle`` on the default config (README)."""


def _interval(entry: dict[str, Any], digits: str) -> str:
    low, high = entry["ci95"]
    return f"{entry['iqm']:{digits}} [{low:{digits}}, {high:{digits}}]"


def _frames(entry: dict[str, Any]) -> str:
    text = _interval(entry, ",.0f")
    return f"{text} ({entry['censored']} censored)" if entry["censored"] else text


def markdown_table(summary: dict[str, Any], oracle: float = ORACLE_RADIUS_ERROR) -> str:
    """The Markdown table of a study's ``summary.json``; an arm's overrides are shown
    without those every arm has (the study's own)."""
    arms = summary["arms"]
    reference = summary["reference"]
    improvement = summary["probability_of_improvement"].get("frames_to_circling", {})
    shared = set.intersection(*(set(arm["overrides"]) for arm in arms.values()))
    header = [
        "arm", "overrides", "seeds", "circled", "frames to circling", "episodes per robot",
        "final radius error (m)", "x oracle", "centre offset (m)",
        f"P(fewer frames than `{reference}`)",
    ]
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for name, arm in arms.items():
        metrics, rate = arm["metrics"], arm["success_rate"]
        own = " ".join(f"`{o}`" for o in arm["overrides"] if o not in shared) or "-"
        if not arm["n"]:
            lines.append("| " + " | ".join([f"`{name}`", own, "0", "not run yet"]) + " |" * 7)
            continue
        p = improvement.get(name)
        cells = [
            f"`{name}`",
            own,
            str(arm["n"]),
            _rate(rate, arm["n"]),
            _frames(metrics["frames_to_circling"]),
            _interval(metrics["episodes_to_circling"], ".1f"),
            _interval(metrics["final_radius_error"], ".3f"),
            f"{metrics['final_radius_error']['iqm'] / oracle:.0f}",
            _interval(metrics["final_center_offset"], ".2f"),
            "-" if p is None else f"{p['value']:.2f} [{p['ci95'][0]:.2f}, {p['ci95'][1]:.2f}]",
        ]
        lines.append("| " + " | ".join(cells) + " |")
    held_out = held_out_table(arms)
    return "\n".join(lines) + (f"\n\n{held_out}" if held_out else "")


def _rate(entry: dict[str, Any], n: int) -> str:
    low, high = entry["ci95"]
    return f"{entry['successes']}/{n} [{low:.2f}, {high:.2f}]"


def held_out_table(arms: dict[str, dict[str, Any]]) -> str:
    """The table of the final policies on the held-out goals (arms evaluated on them):
    seeds circling each goal, seeds circling all goals but at most one, and the IQM of
    the mean radius error about them; empty if no arm has held-out goals."""
    evaluated = {name: arm for name, arm in arms.items() if arm.get("held_out")}
    if not evaluated:
        return ""
    goals = list(next(iter(evaluated.values()))["held_out"]["goals"])
    header = ["arm", "seeds", *(f"circles `{goal}`" for goal in goals)]
    header += [f"circles {len(goals) - 1}+ of {len(goals)}", "held-out radius error (m)"]
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for name, arm in evaluated.items():
        held_out, n = arm["held_out"], arm["n"]
        cells = [f"`{name}`", str(n)]
        cells += [_rate(held_out["goals"][goal], n) for goal in goals]
        cells += [_rate(held_out["all_but_one"], n), _interval(held_out["radius_error"], ".3f")]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if not args or args[0] in ("-h", "--help"):
        usage = "usage: python -m circle_agent.study.markdown STUDY_DIR [oracle=METRES]"
        print(f"{usage}\n\n{__doc__.strip()}", file=sys.stdout if args else sys.stderr)
        return 0 if args else 2
    study_dir, oracle = Path(args[0]), ORACLE_RADIUS_ERROR
    for arg in args[1:]:
        key, _, value = arg.partition("=")
        if key != "oracle":
            print(f"error: {arg}: expected oracle=METRES", file=sys.stderr)
            return 2
        try:
            oracle = float(value)
        except ValueError:
            print(f"error: oracle={value}: not a number of metres", file=sys.stderr)
            return 2
    path = study_dir / "summary.json"
    try:
        summary = json.loads(path.read_text())
        table = markdown_table(summary, oracle)
    except (OSError, ValueError, KeyError, TypeError) as error:
        print(f"error: {path}: {type(error).__name__}: {error}", file=sys.stderr)
        return 2
    print(table)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
