"""The talk's Perlin noise pictures (``python -m circle_agent.noise``); the noise itself
is ``common/perlin.py``, which exploration uses too."""

from circle_agent.common.perlin import PerlinNoise, fade

__all__ = ["PerlinNoise", "fade"]
