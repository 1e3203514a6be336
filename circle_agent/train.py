"""``python -m circle_agent.train``: train DQN on the configured task (``run/train_cli.py``).

Importing this module, the command's first, pauses Python's automatic garbage collection
through the imports; the trainer turns it on again once it is built (``run/startup.py``).
"""

from circle_agent.run.startup import collection_paused

collection_paused()  # before torch's import, until the trainer is built (run/startup.py)

from circle_agent.run.cli import run_by_name  # noqa: E402
from circle_agent.run.train_cli import main  # noqa: E402

__all__ = ["main"]

if __name__ == "__main__":
    run_by_name("circle_agent.train")  # launchers pickle the task by reference
