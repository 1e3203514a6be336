"""One line for Hydra's start-up errors, for every ``python -m circle_agent.*`` entry point.

Hydra reports a misspelled key, a wrong type or an unknown option over
several lines and exits 1. :func:`hydra_entry_point` holds stderr back until
the task function starts (:func:`task_started`); if Hydra exits before that,
its message becomes one ``error: ...`` line and the exit code 2, like the
project's own checks. Once the task runs, stderr is untouched.
"""

from __future__ import annotations

import difflib
import importlib
import io
import re
import sys
from collections.abc import Callable

from circle_agent.run import help as _help  # the resolver of the --help templates
from circle_agent.run.schema_keys import no_such_key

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


_UNKNOWN_KEY = re.compile(
    r"Key '(?P<leaf>[^']+)' not in '(?P<schema>\w+)'; full_key: (?P<full_key>[\w.]+)"
)
_UNKNOWN_OPTION = re.compile(
    r"Could not find '(?P<group>[\w/]+)/(?P<option>[^']+)'; "
    r"Available options in '[^']+': (?P<options>[^;]+)"
)
_BAD_CHOICE = re.compile(
    r"Invalid value '(?P<value>[^']*)', expected one of \[(?P<choices>[^\]]*)\]"
    r"; full_key: (?P<full_key>[\w.]+)"
)
_BAD_TYPE = re.compile(
    r"Value '(?P<value>[^']*)' (?:of type '\w+' could not be converted to (?P<type>\w+)"
    r"|is not a valid (?P<bool>bool))[^;]*; full_key: (?P<full_key>[\w.]+)"
)
_TYPE_WORDS = {"Integer": "an integer", "Float": "a number", "bool": "true or false"}
_NO_DELETION = re.compile(
    r"override ~(?P<override>\S+?)(?:=\S*)?; \w+ \(DictConfig\) does not support deletion"
    r"; full_key: (?P<full_key>[\w.]+)"
)


_NOTHING_TO_DELETE = re.compile(
    r"Could not delete from config\. '(?P<key>[^']+)' does not exist\."
)


def override_error(error: BaseException) -> str:
    """One line in the project's words for an override that a compose or a merge refused:
    Hydra's message with OmegaConf's cause under it (as Hydra's own printer joins them), or
    OmegaConf's message with its key (a checkpoint's config merged with overrides)."""
    from omegaconf.errors import OmegaConfBaseException

    cause = error.__cause__
    text = "\n".join([str(error), *([str(cause)] if isinstance(
        cause, OmegaConfBaseException) else [])])
    return explain(condense(text))


def explain(message: str) -> str:
    """Hydra's one-line message in the project's words where it names a key or an option
    that does not exist, or a value a key does not take: the key, its near misses and the
    keys, options or values there are."""
    if match := _UNKNOWN_KEY.search(message):
        return no_such_key(match["full_key"], match["schema"])
    if match := _UNKNOWN_OPTION.search(message):
        options = [name.strip() for name in match["options"].split(",")]
        group, option = match["group"], match["option"]
        text = f"{group}={option}: no such option; the options: {', '.join(options)}"
        if close := difflib.get_close_matches(option, options, n=1):
            text = f"{group}={option}: no such option (did you mean {group}={close[0]}?); " \
                f"the options: {', '.join(options)}"
        return text
    if match := _BAD_CHOICE.search(message):
        choices = [name.strip() for name in match["choices"].split(",")]
        return f"{match['full_key']}={match['value']}: not one of its values: {', '.join(choices)}"
    if match := _BAD_TYPE.search(message):
        words = _TYPE_WORDS.get(match["type"] or match["bool"], match["type"])
        return f"{match['full_key']}={match['value']}: not {words}"
    if match := _NO_DELETION.search(message):
        key = match["full_key"]
        return f"~{match['override']}: {key} cannot be deleted (a key of the config's " \
            f"schema; set it instead, e.g. {key}=VALUE)"
    if match := _NOTHING_TO_DELETE.search(message):
        # Hydra deletes only a key that holds a value: one that is null (resume) or
        # not in the config at all gets this message.
        key = match["key"]
        return f"~{key}: nothing to delete ({key} is null or not in the config); " \
            "leave the override out"
    return message


LIBRARY_FLAGS = {
    "total_timesteps": "collector.total_frames",
    "learning_rate": "optim.lr",
    "buffer_size": "replay_buffer.size",
    "learning_starts": "collector.init_random_frames",
    "num_envs": "env.num_robots",
    "n_envs": "env.num_robots",
    "target_update_interval": "loss.hard_update_interval",
    "exploration_final_eps": "exploration.eps_end",
}
"""What the flags of other DQN programs (SB3, CleanRL) are called here."""


def refuse_unknown_flags(program: str, args: list[str], keys: Callable[[], list[str]]) -> None:
    """Exit 2 with one line for a ``--flag`` Hydra does not take (``--total-timesteps
    2048``), naming the nearest of ``keys()`` (the app's dotted config keys) as a
    ``key=value`` to write instead. Hydra's own flags are those of its argument parser."""
    from hydra._internal.utils import get_args_parser

    hydra_flags = {flag for action in get_args_parser()._actions for flag in action.option_strings}
    for index, arg in enumerate(args):
        flag, _, value = arg.partition("=")
        if not flag.startswith("-") or flag in hydra_flags or flag.lstrip("-").isdigit():
            continue
        if not value and index + 1 < len(args) and "=" not in args[index + 1]:
            value = args[index + 1]
        name = flag.lstrip("-").replace("-", "_")
        known = keys()
        # --optim-lr, --lr and --learning-rate all mean optim.lr.
        names = {key.rpartition(".")[2]: key for key in known}
        names.update({key.replace(".", "_"): key for key in known})
        hint, key = "", LIBRARY_FLAGS.get(name)
        if key is None and (close := difflib.get_close_matches(name, list(names), n=1)):
            key = names[close[0]]
        if key is not None:
            hint = f" (did you mean {key}={value or '...'}?)"
        print(f"error: {flag}: not an option of {program}; config keys go as key=value"
              f"{hint}; see {program} --help", file=sys.stderr)
        raise SystemExit(2)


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
                    print(f"error: {explain(condense(text))}", file=sys.stderr)
                    raise SystemExit(2) from None
                sys.stderr.write(text)
            raise
        finally:
            task_started()

    return main
