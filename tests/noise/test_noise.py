"""Perlin noise: lattice zeros, smoothness, bounds, band limitation; the pictures CLI."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from circle_agent.noise import PerlinNoise
from tests.conftest import REPO_ROOT, run_module


@pytest.mark.parametrize("dim", [1, 2, 3])
def test_zero_at_lattice_points(dim):
    points = torch.randint(-50, 50, (500, dim)).double()
    assert PerlinNoise(dim, seed=1)(points).abs().max() < 1e-12


@pytest.mark.parametrize("dim", [1, 2, 3])
def test_small_steps_give_small_changes(dim):
    noise = PerlinNoise(dim, seed=2)
    points = torch.rand(2000, dim, dtype=torch.float64) * 20
    step = torch.full((dim,), 1e-4, dtype=torch.float64)
    change = (noise(points + step) - noise(points)).abs().max()
    assert change < 1e-3  # Lipschitz with a constant of a few per lattice unit


@pytest.mark.parametrize("dim", [1, 2, 3])
def test_values_are_bounded(dim):
    noise = PerlinNoise(dim, seed=3)
    points = torch.rand(20000, dim, dtype=torch.float64) * 30
    for values in (noise(points), noise.fractal(points, octaves=4)):
        assert values.abs().max() <= 1.0
        assert values.std() > 0.1  # and not trivially flat


def high_frequency_power_fraction(signal: np.ndarray, samples_per_unit: int, cutoff: float):
    power = np.abs(np.fft.rfft(signal - signal.mean())) ** 2
    frequency = np.fft.rfftfreq(signal.size, d=1 / samples_per_unit)  # cycles per lattice unit
    return power[frequency > cutoff].sum() / power.sum()


def test_noise_is_band_limited_unlike_white_noise():
    samples_per_unit = 32
    x = torch.arange(256 * samples_per_unit, dtype=torch.float64) / samples_per_unit
    noise = PerlinNoise(1, seed=4)(x[:, None]).numpy()
    white = np.random.default_rng(4).uniform(-1, 1, size=x.numel())
    noise_fraction = high_frequency_power_fraction(noise, samples_per_unit, cutoff=2.0)
    white_fraction = high_frequency_power_fraction(white, samples_per_unit, cutoff=2.0)
    assert noise_fraction < 0.05
    assert white_fraction > 0.8  # (16 - 2) / 16 of a flat spectrum up to Nyquist


def test_noise_is_seeded():
    points = torch.rand(100, 2, dtype=torch.float64) * 10
    torch.testing.assert_close(PerlinNoise(2, seed=5)(points), PerlinNoise(2, seed=5)(points))
    assert not torch.allclose(PerlinNoise(2, seed=5)(points), PerlinNoise(2, seed=6)(points))


def test_frequency_scales_the_lattice():
    noise = PerlinNoise(1, seed=7)
    x = torch.rand(100, 1, dtype=torch.float64) * 10
    torch.testing.assert_close(noise(x, frequency=2.0), noise(2 * x))


def test_noise_cli_draws_the_pictures(tmp_path):
    run_dir = tmp_path / "noise"
    result = run_module(
        "circle_agent.noise",
        ["ants.count=20", "ants.steps=40", f"hydra.run.dir={run_dir}"],
        REPO_ROOT,
    )
    assert result.returncode == 0, result.stderr[-2000:]
    for name in ("noise_1d.png", "noise_2d.png", "ants.png", "ants.gif"):
        assert (run_dir / name).stat().st_size > 1000, name
    assert (run_dir / "ants.gif").read_bytes()[:6] == b"GIF89a"
    logged = list((run_dir / "wandb").glob("offline-run-*/files/media/images/noise/*.png"))
    assert len(logged) == 3  # the three PNGs, logged to the offline wandb run
