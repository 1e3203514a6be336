"""Tests of circle_agent/maze and the maze task (circle_agent/tasks/maze)."""
