"""SB3 DQN on this task, ``python -m circle_agent.bench.peer_sb3 [seed=N]`` (see ``peer.py``)."""

import sys

from circle_agent.bench.peer import main

if __name__ == "__main__":
    sys.exit(main("sb3"))
