"""Tests of circle_agent/tasks."""
