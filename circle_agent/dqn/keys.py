"""TensorDict keys that several modules of the DQN wing read and write."""

TRANSITION_KEYS = (
    "observation",
    "action",
    ("next", "observation"),
    ("next", "reward"),
    ("next", "done"),
    ("next", "terminated"),
)
"""What DQN needs of a step; the rest of the collected data is not stored."""

EPSILON_KEY = "epsilon"
"""Where the episode-driven exploration modules record the epsilon they applied."""
