"""SBX DQN on this task, ``python -m circle_agent.bench.peer_sbx [seed=N]`` (see ``peer.py``)."""

import sys

from circle_agent.bench.peer import main

if __name__ == "__main__":
    sys.exit(main("sbx"))
