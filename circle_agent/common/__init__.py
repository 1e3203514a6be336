"""Leaves every wing shares: config options and errors, signal handling, the run dir's
``scalars.csv``, drawing primitives and Perlin noise."""
