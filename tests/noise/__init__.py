"""Tests of circle_agent/noise."""
