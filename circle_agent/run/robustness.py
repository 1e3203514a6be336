"""The robustness table: a greedy policy, and the task's oracle beside it, under perturbations.

``python -m circle_agent.evaluate checkpoint=RUN robustness=true`` drives the
policy through each of the task's perturbed evaluators
(``Task.perturbations``: for the TurtleBot, ``tasks/turtlebot/perturbations.py``)
and the unperturbed one, and does the same with the task's hand-written oracle
where it has one. It prints the table (circling, radius error and centre
offset per perturbation and strength), and writes ``robustness.json`` and
``robustness.png`` (the radius error against the strength, one line per
perturbation, the oracle dashed).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from circle_agent.dqn.network import oracle_actor, q_value_net
from circle_agent.tasks.base import Task

NO_PERTURBATION = ("none", "-")
"""The row of the unperturbed evaluation: (perturbation, strength)."""


def _metrics(evaluator: Any, network: Any) -> dict[str, Any]:
    metrics = evaluator(network, q_value_net(network)).metrics
    return {
        "circling": bool(metrics.circling),
        "radius_error": float(metrics.radius_error),
        "center_offset": float(metrics.center_offset),
    }


def robustness_rows(task: Task, policy: Any, with_oracle: bool = True) -> list[dict[str, Any]]:
    """One row per perturbation and strength (the unperturbed one first): the policy's
    metrics and, where the task has an oracle and ``with_oracle``, the oracle's (``None``
    without)."""
    oracle = None
    if with_oracle:
        try:
            oracle = oracle_actor(task)
        except (AttributeError, ValueError, NotImplementedError):
            oracle = None
    levels = [(*NO_PERTURBATION, None)]
    for name, pairs in task.perturbations().items():
        levels += [(name, label, perturbation) for label, perturbation in pairs]

    def evaluator(perturbation: Any) -> Any:
        if perturbation is None:
            return task.make_evaluator()
        return task.perturbed_evaluator(perturbation)

    rows = []
    for name, label, perturbation in levels:
        # One evaluator drives both: each rollout resets the robot and the noise draws.
        level = evaluator(perturbation)
        try:
            rows.append({
                "perturbation": name,
                "strength": label,
                "policy": _metrics(level, policy),
                "oracle": None if oracle is None else _metrics(level, oracle),
            })
        finally:
            level.close()
    return rows


def robustness_table(rows: list[dict[str, Any]]) -> str:
    """The rows as a Markdown table."""
    header = ["perturbation", "strength", "circling", "radius error (m)", "centre offset (m)",
              "oracle circling", "oracle radius error (m)"]
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for row in rows:
        policy, oracle = row["policy"], row["oracle"]
        cells = [row["perturbation"], row["strength"], _yes(policy["circling"]),
                 f"{policy['radius_error']:.3f}", f"{policy['center_offset']:.3f}"]
        cells += ["-", "-"] if oracle is None else [
            _yes(oracle["circling"]), f"{oracle['radius_error']:.4f}"]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _yes(value: bool) -> str:
    return "yes" if value else "no"


def robustness_figure(rows: list[dict[str, Any]], path: Path) -> Path:
    """Radius error against strength (0: none, then each listed strength), one line per
    perturbation; the oracle dashed, in the same colour."""
    from circle_agent.common.plots import plt, save_figure

    fig, ax = plt.subplots(figsize=(7.5, 5.4), dpi=110)
    base = rows[0]
    names = list(dict.fromkeys(row["perturbation"] for row in rows[1:]))
    for colour, name in zip(plt.cm.tab10.colors, names, strict=False):
        own = [base, *(row for row in rows if row["perturbation"] == name)]
        x = range(len(own))
        ax.plot(x, [row["policy"]["radius_error"] for row in own], "o-", color=colour,
                lw=1.3, ms=3, label=f"{name}: {own[1]['strength']} ... {own[-1]['strength']}")
        if all(row["oracle"] is not None for row in own):
            ax.plot(x, [row["oracle"]["radius_error"] for row in own], "--", color=colour, lw=0.9)
    ax.axhline(0.25, color="black", lw=0.8, ls=":", label="the circling threshold, 0.25 m")
    ax.set_yscale("log")
    ax.set_xlabel("strength: 0 none, then each of the table's strengths, weakest first")
    ax.set_ylabel("radius error (m)")
    ax.set_title("the policy (solid) and the oracle (dashed) under perturbations", fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.13), ncol=2)
    return save_figure(fig, path)
