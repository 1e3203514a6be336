"""Perlin (gradient) noise in 1, 2 and 3 dimensions, vectorised in torch.

Following the talk in ``shared/seeds/000_7c51594df0a2c007.txt``: unit-spaced
lattice points each carry a random gradient; the noise at ``x`` blends the
dot products of the surrounding corners' gradients with the offsets from them
to ``x``, weighted by the smoothstep ``6t^5 - 15t^4 + 10t^3``. The value is 0
at every lattice point, changes smoothly, is bounded, and cannot flip sign
more than about twice per lattice unit: band-limited, unlike white noise.
:func:`PerlinNoise.fractal` sums octaves. With three dimensions the third can
be time, so a 2-D field drifts smoothly.

This module is the project's one implementation of Perlin noise; the
noise pictures (``python -m circle_agent.noise``) and exploration use it.
"""

from __future__ import annotations

import itertools
import math

import torch

_PERIOD = 256


def fade(t: torch.Tensor) -> torch.Tensor:
    """Perlin's smoothstep ``6t^5 - 15t^4 + 10t^3``: 0 and 1 with zero slope and curvature."""
    return t * t * t * (t * (t * 6 - 15) + 10)


class PerlinNoise:
    """Seeded gradient noise over ``dim``-dimensional points ``[..., dim]`` -> ``[...]``.

    Gradients are uniform in [-1, 1] (1-D) or uniform unit vectors (2-D, 3-D),
    hashed from the integer lattice with a seeded permutation (period 256).
    Values are scaled by ``2 / sqrt(dim)`` so they lie in [-1, 1].
    """

    def __init__(self, dim: int, seed: int = 0):
        if dim not in (1, 2, 3):
            raise ValueError(f"dim must be 1, 2 or 3 (got {dim})")
        generator = torch.Generator().manual_seed(seed)
        self.dim = dim
        self.permutation = torch.randperm(_PERIOD, generator=generator)
        if dim == 1:
            gradients = torch.rand(_PERIOD, 1, generator=generator, dtype=torch.float64) * 2 - 1
        else:
            gradients = torch.randn(_PERIOD, dim, generator=generator, dtype=torch.float64)
            gradients = gradients / gradients.norm(dim=-1, keepdim=True)
        self.gradients = gradients
        self.corners = torch.tensor(list(itertools.product((0, 1), repeat=dim)))

    def _hash(self, lattice: torch.Tensor) -> torch.Tensor:
        index = torch.zeros(lattice.shape[:-1], dtype=torch.long)
        for axis in range(self.dim):
            index = self.permutation[(index + lattice[..., axis]) % _PERIOD]
        return index

    def __call__(self, points: torch.Tensor, frequency: float = 1.0) -> torch.Tensor:
        """Noise at ``points`` ``[..., dim]``; ``frequency`` lattice cells per unit."""
        points = torch.as_tensor(points, dtype=torch.float64) * frequency
        if points.shape[-1] != self.dim:
            raise ValueError(f"points must end in {self.dim} coordinates, got {points.shape}")
        base = torch.floor(points)
        offset = points - base
        weight = fade(offset)
        lattice = base.long()
        value = torch.zeros(points.shape[:-1], dtype=torch.float64)
        for corner in self.corners:
            gradient = self.gradients[self._hash(lattice + corner)]
            dot = (gradient * (offset - corner)).sum(-1)
            blend = torch.where(corner.bool(), weight, 1 - weight).prod(-1)
            value = value + blend * dot
        return value * (2 / math.sqrt(self.dim))

    def fractal(
        self,
        points: torch.Tensor,
        octaves: int = 1,
        frequency: float = 1.0,
        persistence: float = 0.5,
        lacunarity: float = 2.0,
    ) -> torch.Tensor:
        """Sum of ``octaves`` layers, each ``lacunarity`` x the frequency and
        ``persistence`` x the amplitude of the last, normalised to [-1, 1]."""
        total = torch.zeros(torch.as_tensor(points).shape[:-1], dtype=torch.float64)
        amplitude, norm = 1.0, 0.0
        for octave in range(octaves):
            # A shift per octave keeps the octaves' lattice points apart.
            shifted = torch.as_tensor(points, dtype=torch.float64) + 17.31 * octave
            total = total + amplitude * self(shifted, frequency * lacunarity**octave)
            norm += amplitude
            amplitude *= persistence
        return total / norm
