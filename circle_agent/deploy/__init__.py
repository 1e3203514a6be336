"""A trained policy on a robot, without torch: :class:`CircleController` drives an exported
policy (``python -m circle_agent.export``) with numpy and onnxruntime alone
(``pip install -e ".[deploy]"``); ``ros2_node.py`` puts it on a TurtleBot3 through ROS 2."""

from circle_agent.deploy.controller import CircleController, CommandLoop, yaw_of_quaternion

__all__ = ["CircleController", "CommandLoop", "yaw_of_quaternion"]
