"""Seeded test terrains for the map: ridged, DEM-like, drivable rough, and pits, ditch and cliff.

All are rasters (``Terrain`` without a height function, bilinear between samples, as the physics
heightfield and a loaded DEM are), built from band-limited Gaussian noise made by filtering white
noise in the Fourier domain; every random choice flows from ``seed``.

- ``ridged_terrain``: multi-octave *ridged* noise, sum of a_k (1 - |n_k|)^2, whose octaves fold
  into sharp crests (flanks well above 1 rad) over rolling ground.
- ``dem_like_terrain``: a fractional Brownian surface with the power-law spectrum of surveyed
  elevation models (P(k) ~ k^-beta, beta = 2.4, the usual range for natural relief being 2-2.6),
  features under 1.5 m tapered off as a survey's resolution does, valley-cut by a ridge term,
  with a surveyed-DEM-like 4 cm roughness of sub-metre features.
- ``rough_drivable_terrain``: undulating, bumpy ground a Husky can drive (slopes up to about
  28 deg at the steepest point, mostly well below).
- ``pits_terrain``: gently rolling ground with pits 3-7 m deep, a ditch and a cliff (a drop of
  several metres across the area), the negative obstacles a LiDAR cannot see into.
"""

from __future__ import annotations

import numpy as np

from gpnav.grid import GridGeometry
from gpnav.simulation.terrain import Terrain


def band_noise(
    shape: tuple[int, int], resolution_m: float, wavelength_m: float, rng: np.random.Generator
) -> np.ndarray:
    """Unit-variance Gaussian noise (H x W) whose features are about ``wavelength_m`` across."""
    white = rng.standard_normal(shape)
    ky = np.fft.fftfreq(shape[0], d=resolution_m)[:, None]
    kx = np.fft.fftfreq(shape[1], d=resolution_m)[None, :]
    k0 = 1.0 / wavelength_m
    gain = np.exp(-0.5 * ((kx * kx + ky * ky) / (0.5 * k0) ** 2))
    field = np.real(np.fft.ifft2(np.fft.fft2(white) * gain))
    return field / max(float(field.std()), 1e-12)


def power_law_noise(
    shape: tuple[int, int],
    resolution_m: float,
    beta: float,
    rng: np.random.Generator,
    max_wavelength_m: float = 40.0,
    min_wavelength_m: float = 1.5,
) -> np.ndarray:
    """Unit-variance fractional Brownian surface: power spectrum ~ k^-beta between
    1/max_wavelength and 1/min_wavelength (a survey's resolution), tapered beyond."""
    white = rng.standard_normal(shape)
    ky = np.fft.fftfreq(shape[0], d=resolution_m)[:, None]
    kx = np.fft.fftfreq(shape[1], d=resolution_m)[None, :]
    k = np.hypot(kx, ky)
    gain = np.maximum(k, 1.0 / max_wavelength_m) ** (-beta / 2.0)
    gain *= np.exp(-((k * min_wavelength_m) ** 2))
    gain[0, 0] = 0.0
    field = np.real(np.fft.ifft2(np.fft.fft2(white) * gain))
    return (field - field.mean()) / max(float(field.std()), 1e-12)


def _geometry(size_m: float, resolution_m: float) -> GridGeometry:
    return GridGeometry.centred(size_m, size_m, resolution_m)


def ridged_terrain(seed: int = 0, size_m: float = 40.0, resolution_m: float = 0.1) -> Terrain:
    """Ridged multi-octave noise: crests 1.5-3 m high with flanks steeper than 1 rad."""
    rng = np.random.default_rng(seed)
    g = _geometry(size_m, resolution_m)
    z = np.zeros(g.shape)
    for wavelength, amplitude in ((12.0, 2.2), (6.0, 0.9), (3.0, 0.35), (1.5, 0.12)):
        n = band_noise(g.shape, resolution_m, wavelength, rng)
        z += amplitude * (1.0 - np.minimum(np.abs(n), 1.5) / 1.5) ** 2
    z += 0.02 * band_noise(g.shape, resolution_m, 0.4, rng)
    return Terrain(z - np.median(z), g, f"ridged-{seed}")


def dem_like_terrain(seed: int = 0, size_m: float = 40.0, resolution_m: float = 0.1) -> Terrain:
    """A surveyed-DEM-like surface: fBm relief (beta 2.4, 0.6 m std), ridges, 4 cm roughness."""
    rng = np.random.default_rng(seed)
    g = _geometry(size_m, resolution_m)
    relief = 0.6 * power_law_noise(g.shape, resolution_m, 2.4, rng)
    ridge = band_noise(g.shape, resolution_m, 10.0, rng)
    ridges = 0.9 * (1.0 - np.minimum(np.abs(ridge), 1.0)) ** 3
    roughness = 0.04 * band_noise(g.shape, resolution_m, 0.8, rng)
    z = relief + ridges + roughness
    return Terrain(z - np.median(z), g, f"dem-like-{seed}")


def rough_drivable_terrain(
    seed: int = 0, size_m: float = 30.0, resolution_m: float = 0.1
) -> Terrain:
    """Rough ground a Husky can drive: undulations and bumps, slopes mostly below 15 deg."""
    rng = np.random.default_rng(seed)
    g = _geometry(size_m, resolution_m)
    z = (
        0.25 * band_noise(g.shape, resolution_m, 8.0, rng)
        + 0.06 * band_noise(g.shape, resolution_m, 2.0, rng)
        + 0.015 * band_noise(g.shape, resolution_m, 0.5, rng)
    )
    return Terrain(z - np.median(z), g, f"rough-{seed}")


def pits_terrain(seed: int = 0, size_m: float = 30.0, resolution_m: float = 0.1) -> Terrain:
    """Rolling ground with three pits (3-7 m deep, 2-4 m across), a ditch and a cliff.

    The cliff runs along x = 9 m (ground beyond it drops 4 m); the ditch (1.2 m wide, 2 m deep)
    crosses y = -6 m for x < 4 m; the pits are placed at random (seeded) in |x|, |y| < 8 m away
    from the origin's 2 m disc.
    """
    rng = np.random.default_rng(seed)
    g = _geometry(size_m, resolution_m)
    xs, ys = g.cell_centres()
    z = 0.15 * band_noise(g.shape, resolution_m, 8.0, rng) + 0.02 * band_noise(
        g.shape, resolution_m, 1.0, rng
    )
    placed: list[tuple[float, float, float]] = []
    while len(placed) < 3:
        cx, cy = rng.uniform(-8.0, 8.0, 2)
        radius = rng.uniform(1.0, 2.0)
        if np.hypot(cx, cy) < radius + 2.0 or any(
            np.hypot(cx - px, cy - py) < radius + pr + 1.0 for px, py, pr in placed
        ):
            continue
        placed.append((float(cx), float(cy), float(radius)))
        depth = rng.uniform(3.0, 7.0)
        inside = np.hypot(xs - cx, ys - cy) <= radius
        z = np.where(inside, z - depth, z)
    ditch = (np.abs(ys + 6.0) <= 0.6) & (xs < 4.0)
    z = np.where(ditch, z - 2.0, z)
    z = np.where(xs > 9.0, z - 4.0, z)
    return Terrain(z, g, f"pits-{seed}")
