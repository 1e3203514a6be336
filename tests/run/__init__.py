"""Tests of circle_agent/run."""
