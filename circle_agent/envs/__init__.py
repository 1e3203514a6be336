"""The TurtleBot circle task (dm_control) and its TorchRL adaptation."""

from circle_agent.envs.factory import make_env, make_reward

__all__ = ["make_env", "make_reward"]
