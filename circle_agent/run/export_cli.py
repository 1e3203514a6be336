"""The ``python -m circle_agent.export`` CLI: a checkpoint's greedy policy, out of torch.

    python -m circle_agent.export checkpoint=PATH [format=onnx|torchscript] [out=DIR]

``PATH`` is a checkpoint file or a run dir (its ``checkpoints/best.pt``); config overrides
are those of ``python -m circle_agent.evaluate`` (``goal.radius=2`` commands another
circle for a goal-conditioned policy). It writes into ``out`` (default: ``export/`` beside
the checkpoint):

* ``policy.onnx`` (``torch.onnx.export``, checked by ``onnx.checker``) or ``policy.pt``
  (TorchScript): observation ``[batch, size]`` float32 -> greedy action index ``[batch]``
  int64;
* ``policy.json``: the task's contract (``Task.export_contract``: the observation's frame,
  scale and history, the omega of each action, the linear speed, the control period, the
  commanded circle), the format, the model's file and its input and output names.

``circle_agent.deploy.CircleController`` drives the ONNX export with numpy and onnxruntime.
A bad key or value, or a missing checkpoint, exits with code 2 and one line; nothing is
written then.
"""

from __future__ import annotations

import json
import sys
import warnings
from pathlib import Path

import torch
from torch import nn

from circle_agent.deploy.controller import CONTRACT
from circle_agent.dqn.network import q_value_net
from circle_agent.run.config import ConfigError
from circle_agent.run.evaluate_cli import checked, load, parse_overrides
from circle_agent.run.help import command_parser

FORMATS = {"onnx": "policy.onnx", "torchscript": "policy.pt"}
INPUT, OUTPUT = "observation", "action"


class GreedyPolicy(nn.Module):
    """Observation ``[batch, size]`` -> the index of its largest action value ``[batch]``."""

    def __init__(self, action_values: nn.Module) -> None:
        super().__init__()
        self.action_values = action_values

    def forward(self, observation: torch.Tensor) -> torch.Tensor:
        return self.action_values(observation).argmax(-1)


def export(policy: nn.Module, size: int, fmt: str, path: Path) -> None:
    """Write ``policy`` (observations of ``size``) to ``path`` in format ``fmt``."""
    example = torch.zeros(2, size)
    if fmt == "torchscript":
        torch.jit.save(torch.jit.trace(policy, example), str(path))
        return
    import onnx

    with warnings.catch_warnings():  # the exporter's notes on its own internals
        warnings.simplefilter("ignore")
        torch.onnx.export(
            policy,
            (example,),
            str(path),
            input_names=[INPUT],
            output_names=[OUTPUT],
            dynamic_shapes=({0: torch.export.Dim("batch")},),
            dynamo=True,
            verbose=False,
        )
    onnx.checker.check_model(onnx.load(str(path)), full_check=True)


_PARSER = command_parser(
    "python -m circle_agent.export",
    "Export a checkpoint's greedy policy (observation -> action index) with the contract a\n"
    "controller needs (policy.json), for circle_agent.deploy.CircleController or a robot.\n"
    "Exit code 2 and one line for a missing checkpoint or a bad key or value.",
    [
        "python -m circle_agent.export checkpoint=outputs/2026-12-12/10-00-00   # ONNX",
        "python -m circle_agent.export checkpoint=RUN_DIR format=torchscript out=DIR",
    ],
)
_PARSER.add_argument(
    "overrides",
    nargs="*",
    metavar="key=value",
    help="checkpoint=PATH (a checkpoint file or a run dir: its checkpoints/best.pt), "
    "format=onnx|torchscript, out=DIR, then any config key of the run",
)


def main(argv: list[str] | None = None) -> int:
    """CLI entry point; returns the exit code."""
    args = _PARSER.parse_args(sys.argv[1:] if argv is None else argv)

    def parse_and_load():
        own, overrides = parse_overrides(args.overrides, extra=("format",))
        fmt = own.pop("format", "onnx")
        if fmt not in FORMATS:
            raise ConfigError(f"format: expected onnx or torchscript (got {fmt!r})")
        if own.get("policy", "checkpoint") != "checkpoint":
            raise ConfigError("policy: export takes checkpoint=PATH")
        out = Path(own.pop("out")) if "out" in own else None
        return fmt, out, *load(own, overrides)

    loaded = checked(parse_and_load)
    if loaded is None:
        return 2
    fmt, out, policy, _, task, where, name = loaded
    out = where / "export" if out is None else out
    out.mkdir(parents=True, exist_ok=True)
    greedy = GreedyPolicy(q_value_net(policy)).eval()
    export(greedy, task.observation_size, fmt, out / FORMATS[fmt])
    contract = {
        "format": fmt,
        "model": FORMATS[fmt],
        "input": INPUT,
        "output": OUTPUT,
        **task.export_contract(),
        "source": {"checkpoint": str(where / name)},
    }
    (out / CONTRACT).write_text(json.dumps(contract, indent=2) + "\n")
    print(f"wrote {out / FORMATS[fmt]} and {out / CONTRACT}")
    return 0
