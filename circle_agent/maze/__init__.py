"""The Q-learning mazes of the reinforcement-learning talk (1-D and 5 x 5), as
TorchRL environments, with the talk's tabular learner and pictures."""

from circle_agent.maze.layouts import MAZE_1D, MAZE_2D, MazeLayout, make_layout

__all__ = ["MAZE_1D", "MAZE_2D", "MazeLayout", "make_layout"]
