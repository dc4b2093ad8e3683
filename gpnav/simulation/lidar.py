"""A VLP-16-like spinning LiDAR, intersected exactly with a terrain's height function.

Rays are marched outward on a shared, slowly growing range grid and the first crossing below the
surface is refined by bisection, all vectorised over rays. The robot's own body is not part of the
terrain, so the sensor never sees it.
"""

from __future__ import annotations

import numpy as np

from gpnav.config import LidarConfig
from gpnav.simulation.terrain import Terrain


def rotation_rpy(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """R = Rz(yaw) Ry(pitch) Rx(roll): sensor-to-fixed rotation (ROS convention)."""
    cr, sr = np.cos(roll), np.sin(roll)
    cp, sp = np.cos(pitch), np.sin(pitch)
    cy, sy = np.cos(yaw), np.sin(yaw)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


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
        chunk: int = 4096,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Points hit (N, 3) in the sensor frame and their ring numbers (N,).

        ``origin`` (3,) and ``rotation`` (3 x 3, sensor-to-fixed) give the sensor pose.
        """
        origin = np.asarray(origin, dtype=np.float64)
        world_dirs = self.directions @ rotation.T
        zmax = float(np.max(terrain.heights))
        # A ray that starts above every hill and points up never comes down.
        candidate = ~((world_dirs[:, 2] >= 0) & (origin[2] > zmax))
        idx = np.flatnonzero(candidate)
        hit_t = np.full(len(world_dirs), np.nan)
        t = self._ranges
        for start in range(0, len(idx), chunk):
            sel = idx[start : start + chunk]
            d = world_dirs[sel]
            px = origin[0] + d[:, None, 0] * t[None, :]
            py = origin[1] + d[:, None, 1] * t[None, :]
            pz = origin[2] + d[:, None, 2] * t[None, :]
            below = (pz <= terrain.height(px, py)) & terrain.inside(px, py)
            has = below.any(axis=1)
            k = np.argmax(below, axis=1)
            rows = np.flatnonzero(has & (k > 0))
            if rows.size == 0:
                continue
            lo = t[k[rows] - 1].copy()
            hi = t[k[rows]].copy()
            dd = d[rows]
            for _ in range(12):
                mid = 0.5 * (lo + hi)
                p = origin + dd * mid[:, None]
                under = p[:, 2] <= terrain.height(p[:, 0], p[:, 1])
                hi = np.where(under, mid, hi)
                lo = np.where(under, lo, mid)
            hit_t[sel[rows]] = 0.5 * (lo + hi)
        ok = np.isfinite(hit_t)
        r = hit_t[ok]
        if self.config.range_noise_m > 0:
            rng = rng if rng is not None else np.random.default_rng(0)
            r = r + rng.normal(0.0, self.config.range_noise_m, size=r.shape)
        points = self.directions[ok] * r[:, None]
        return points, self.ring[ok]
