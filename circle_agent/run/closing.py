"""The few lines a training command prints when its run ends: where to look next."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from circle_agent.run.checkpoint import BEST, CHECKPOINT_DIR


def _value(value: Any) -> str:
    """Floats to three significant digits, large ones (a return, seconds) whole."""
    if not isinstance(value, float):
        return str(value)
    return f"{value:.0f}" if abs(value) >= 100 else f"{value:.3g}"


def _first_success(summary: dict[str, Any]) -> str:
    """``first circling: 50176 frames, 21.3 s`` (the task's word for success)."""
    key = next((k for k in summary if k.startswith("first_") and k.endswith("_frames")), None)
    if key is None:
        return "first success: -"
    word = key.removeprefix("first_").removesuffix("_frames")
    frames = summary[key]
    if frames is None:
        return f"first {word}: not reached"
    seconds = summary.get(f"first_{word}_wall_time_s")
    return f"first {word}: {frames} frames, {_value(seconds)} s"


def wandb_sync_command(run_dir: Path) -> str | None:
    """``wandb sync`` of the run's offline folders (a resumed run has one per
    process, with the same run id: synced together they make one run)."""
    folders = sorted((Path(run_dir) / "wandb").glob("offline-run-*"))
    if not folders:
        return None
    ids = {folder.name.rsplit("-", 1)[-1] for folder in folders}
    if len(folders) == 1 or len(ids) != 1:
        return "wandb sync " + " ".join(str(folder) for folder in folders)
    return f"wandb sync {Path(run_dir) / 'wandb'}/offline-run-*-{ids.pop()}"


def closing_summary(summary: dict[str, Any], run_dir: Path, logger_kind: str) -> str:
    """Run dir and frames, first success and final evaluation, ``best.pt``, the
    ``wandb sync`` command (``logger=wandb``) and the report command."""
    run_dir = Path(run_dir)
    final = summary.get("final_eval") or {}
    evaluation = ", ".join(f"{key} {_value(value)}" for key, value in final.items()) or "-"
    lines = [
        f"run dir: {run_dir} ({summary['frames']} frames, {_value(summary['wall_time_s'])} s)",
        f"{_first_success(summary)}; final evaluation: {evaluation}",
    ]
    best = run_dir / CHECKPOINT_DIR / BEST
    lines.append(f"best checkpoint: {best}" if best.is_file() else "best checkpoint: none")
    sync = wandb_sync_command(run_dir) if logger_kind == "wandb" else None
    if sync:
        lines.append(f"wandb (offline): {sync}")
    lines.append(f"report: python -m circle_agent.report {run_dir}")
    return "\n".join(lines)
