"""Perlin noise (``perlin.py``) and the talk's pictures of it (``pictures.py``)."""

from circle_agent.noise.perlin import PerlinNoise, fade

__all__ = ["PerlinNoise", "fade"]
