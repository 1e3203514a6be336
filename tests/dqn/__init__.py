"""Tests of circle_agent/dqn."""
