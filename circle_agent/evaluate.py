"""``python -m circle_agent.evaluate checkpoint=PATH``: greedy evaluation (``run/evaluate_cli``)."""

import sys

from circle_agent.run.evaluate_cli import main

__all__ = ["main"]

if __name__ == "__main__":
    sys.exit(main())
