"""``python -m circle_agent.train``: train DQN on the configured task (``run/train_cli.py``).

Run as the program, this module pauses Python's automatic garbage collection through the
imports and freezes what they made, and the trainer turns collection on again
(``run/startup.py``). Imported by name (the launchers' workers, a process that
``multiprocessing`` spawns, which runs it as ``__mp_main__``), it changes nothing.
"""

from circle_agent.run.startup import collection_paused, kept_unscanned

if __name__ == "__main__":
    collection_paused()  # before torch's import, until the trainer resumes it

from circle_agent.run.cli import run_by_name
from circle_agent.run.train_cli import main

__all__ = ["main"]

if __name__ == "__main__":
    kept_unscanned()  # what the imports made
    run_by_name("circle_agent.train")  # launchers pickle the task by reference
