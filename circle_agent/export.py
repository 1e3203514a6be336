"""``python -m circle_agent.export checkpoint=PATH``: the greedy policy as ONNX or TorchScript
(``run/export_cli.py``)."""

import sys

from circle_agent.run.export_cli import main

__all__ = ["main"]

if __name__ == "__main__":
    sys.exit(main())
