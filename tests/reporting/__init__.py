"""Tests of circle_agent/reporting."""
