"""A VLP-16-like spinning LiDAR, intersected exactly with a terrain's height function.

Rays are marched outward on a shared, slowly growing range grid and the first crossing below the
surface is refined by bisection, all vectorised over rays. The robot's own body is not part of the
terrain, so the sensor never sees it.
"""

from __future__ import annotations

import numpy as np

from gpnav.config import LidarConfig
from gpnav.simulation.terrain import Terrain


class Lidar:
    """Beam pattern of ``LidarConfig`` and ray casting against a ``Terrain``."""

    def __init__(self, config: LidarConfig | None = None) -> None:
        self.config = config or LidarConfig()
        c = self.config
        half = np.deg2rad(c.vertical_fov_deg) / 2
        elevation = np.linspace(-half, half, c.beams) if c.beams > 1 else np.zeros(1)
        azimuth = np.linspace(-np.pi, np.pi, c.azimuth_samples, endpoint=False)
        el, az = np.meshgrid(elevation, azimuth, indexing="ij")
        self.ring = np.repeat(np.arange(c.beams, dtype=np.uint16), c.azimuth_samples)
        self.directions = np.stack(
            [np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)], axis=-1
        ).reshape(-1, 3)
        ranges = [c.min_range_m]
        while ranges[-1] < c.max_range_m:
            ranges.append(ranges[-1] + max(0.05, 0.02 * ranges[-1]))
        self._ranges = np.minimum(np.asarray(ranges), c.max_range_m)

    def cast(
        self,
        terrain: Terrain,
        origin: np.ndarray,
        rotation: np.ndarray,
        rng: np.random.Generator | None = None,
        chunk: int = 2048,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Points hit (N, 3) in the sensor frame and their ring numbers (N,).

        ``origin`` (3,) and ``rotation`` (3 x 3, sensor-to-fixed) give the sensor pose. Each ray
        is marched only over the ranges where it can meet the ground: between the heights of the
        highest and the lowest terrain within ``max_range_m`` of the sensor.
        """
        origin = np.asarray(origin, dtype=np.float64)
        world_dirs = self.directions @ rotation.T
        zmin, zmax = self._local_height_range(terrain, origin)
        t = self._ranges
        t_lo, t_hi = _ray_windows(world_dirs[:, 2], origin[2], zmin, zmax, t[0], t[-1])
        idx = np.flatnonzero(t_lo <= t_hi)
        k_lo = np.maximum(np.searchsorted(t, t_lo[idx], side="right") - 1, 0)
        k_hi = np.minimum(np.searchsorted(t, t_hi[idx], side="left"), len(t) - 1)
        # Rays sorted by their window share a tight block of ranges, marched densely.
        order = np.lexsort((k_lo, k_hi))
        idx, k_lo, k_hi = idx[order], k_lo[order], k_hi[order]
        hit_t = np.full(len(world_dirs), np.nan)
        for start in range(0, len(idx), chunk):
            sel = slice(start, start + chunk)
            rays = idx[sel]
            c0, c1 = int(k_lo[sel].min()), int(k_hi[sel].max()) + 1
            tt = t[c0:c1]
            d = world_dirs[rays]
            px = origin[0] + d[:, None, 0] * tt[None, :]
            py = origin[1] + d[:, None, 1] * tt[None, :]
            pz = origin[2] + d[:, None, 2] * tt[None, :]
            below = (pz <= terrain.height(px, py)) & terrain.inside(px, py)
            k = c0 + np.argmax(below, axis=1)
            rows = np.flatnonzero(below.any(axis=1) & (k > 0))
            if rows.size == 0:
                continue
            lo, hi = t[k[rows] - 1].copy(), t[k[rows]].copy()
            dd = d[rows]
            for _ in range(12):
                mid = 0.5 * (lo + hi)
                q = origin + dd * mid[:, None]
                under = q[:, 2] <= terrain.height(q[:, 0], q[:, 1])
                hi = np.where(under, mid, hi)
                lo = np.where(under, lo, mid)
            hit_t[rays[rows]] = 0.5 * (lo + hi)
        ok = np.isfinite(hit_t)
        r = hit_t[ok]
        if self.config.range_noise_m > 0:
            rng = rng if rng is not None else np.random.default_rng(0)
            r = r + rng.normal(0.0, self.config.range_noise_m, size=r.shape)
        points = self.directions[ok] * r[:, None]
        return points, self.ring[ok]

    def _local_height_range(self, terrain: Terrain, origin: np.ndarray) -> tuple[float, float]:
        """Lowest and highest raster heights within max range of the sensor, with a margin for
        an analytic surface that runs between the raster's samples."""
        g = terrain.geometry
        reach = self.config.max_range_m
        lo = g.world_to_cell(origin[:2] - reach)
        hi = g.world_to_cell(origin[:2] + reach)
        r0, c0 = np.maximum(lo, 0)
        r1, c1 = np.minimum(hi + 1, g.shape)
        window = terrain.heights[r0:r1, c0:c1]
        if window.size == 0:
            return np.inf, -np.inf
        margin = 0.05 if terrain.height_fn is None else 0.1
        return float(window.min()) - margin, float(window.max()) + margin


def _ray_windows(
    dz: np.ndarray, oz: float, zmin: float, zmax: float, t_min: float, t_max: float
) -> tuple[np.ndarray, np.ndarray]:
    """Per ray, the range interval [t_lo, t_hi] (m) over which its height lies in [zmin, zmax]
    (the ray z is oz + t dz); empty (t_lo > t_hi) where it never does within [t_min, t_max]."""
    with np.errstate(divide="ignore", invalid="ignore"):
        down = dz < 0
        t_hi = np.where(down, (oz - zmin) / -dz, np.where(dz > 0, (zmax - oz) / dz, np.inf))
        t_hi = np.where((dz >= 0) & (oz > zmax), -np.inf, t_hi)
        t_lo = np.where(down & (oz > zmax), (oz - zmax) / -dz, t_min)
    return np.maximum(t_lo, t_min), np.minimum(t_hi, t_max)
