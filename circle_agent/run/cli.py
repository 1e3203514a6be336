"""One line for Hydra's start-up errors, for every ``python -m circle_agent.*`` entry point.

Hydra reports a misspelled key, a wrong type or an unknown option over
several lines and exits 1. :func:`hydra_entry_point` holds stderr back until
the task function starts (:func:`task_started`); if Hydra exits before that,
its message becomes one ``error: ...`` line and the exit code 2, like the
project's own checks. Once the task runs, stderr is untouched.
"""

from __future__ import annotations

import importlib
import io
import sys
from collections.abc import Callable

from circle_agent.run import help as _help  # the resolver of the --help templates

_held: dict[str, object] = {}
_NOISE = ("Set the environment variable HYDRA_FULL_ERROR", "To append to your config use")


def condense(message: str) -> str:
    """Hydra's multi-line message as one line (option lists comma-joined; of a
    Python traceback, e.g. from a launcher plugin, only the exception line)."""
    parts: list[str] = []
    in_traceback = False
    for raw in message.splitlines():
        line = raw.strip()
        if line.startswith("Config search path"):
            break
        if line.startswith("Traceback (most recent call last)"):
            in_traceback = True
            continue
        if in_traceback and raw.startswith(" "):
            continue  # a frame of the traceback
        in_traceback = False
        if not line or line.startswith(_NOISE):
            continue
        if raw.startswith("\t") and parts and not parts[-1].endswith(":"):
            parts[-1] += f", {line}"
        elif raw.startswith("\t"):
            parts[-1] += f" {line}"
        else:
            parts.append(line)
    return "; ".join(parts)


def task_started() -> None:
    """Call first thing in a Hydra task function: stderr goes live again."""
    real = _held.pop("stderr", None)
    if real is not None:
        held = sys.stderr
        sys.stderr = real
        if isinstance(held, io.StringIO):
            real.write(held.getvalue())


def run_by_name(module: str) -> None:
    """Call ``module.main()`` with the module imported by its name.

    ``python -m circle_agent.train`` executes the file as ``__main__``. Launcher
    plugins (submitit, Ray) send the task to their workers with cloudpickle,
    which copies whatever lives in ``__main__`` by value; a dataclass copied so
    loses its fields under the cloudpickle 2.x that hydra-ray-launcher pins
    (``dataclasses.asdict`` gives ``{}``). Imported by name, the task and its
    classes travel by reference and are imported again on the worker.
    """
    importlib.import_module(module).main()


def hydra_entry_point(hydra_main: Callable[[], object]) -> Callable[[], None]:
    """Wrap a ``@hydra.main`` function into a console entry point."""

    def main() -> None:
        if "--help" in sys.argv[1:] or "-h" in sys.argv[1:]:
            _help.format_groups_only_where_asked()
        real, held = sys.stderr, io.StringIO()
        _held["stderr"] = real
        sys.stderr = held
        try:
            hydra_main()
        except SystemExit as exit_:
            if "stderr" in _held:  # Hydra stopped before the task started
                sys.stderr = _held.pop("stderr")
                text = held.getvalue()
                if exit_.code not in (0, None) and text.strip():
                    print(f"error: {condense(text)}", file=sys.stderr)
                    raise SystemExit(2) from None
                sys.stderr.write(text)
            raise
        finally:
            task_started()

    return main
