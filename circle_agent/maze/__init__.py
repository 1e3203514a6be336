"""The Q-learning talk's tabular learner and pictures, on the mazes of ``tasks/maze``
(1-D and 5 x 5; ``python -m circle_agent.maze``)."""

from circle_agent.tasks.maze.layouts import MAZE_1D, MAZE_2D, MazeLayout, make_layout

__all__ = ["MAZE_1D", "MAZE_2D", "MazeLayout", "make_layout"]
