"""``python -m circle_agent.train``: train DQN on the configured task (``run/train_cli.py``)."""

from circle_agent.run.cli import run_by_name
from circle_agent.run.train_cli import main

__all__ = ["main"]

if __name__ == "__main__":
    run_by_name("circle_agent.train")  # launchers pickle the task by reference
