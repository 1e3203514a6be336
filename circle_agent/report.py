"""``python -m circle_agent.report PATH``: the offline dashboard (``reporting/dashboard.py``)."""

import sys

from circle_agent.reporting.dashboard import main

__all__ = ["main"]

if __name__ == "__main__":
    sys.exit(main())
