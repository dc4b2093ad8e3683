"""A VLP-16-like spinning LiDAR, intersected exactly with a terrain's height function.

Rays are marched outward on a shared, slowly growing range grid and the first crossing below the
surface is refined by bisection, all vectorised over rays. The robot's own body is not part of the
terrain, so the sensor never sees it. A raster terrain (no analytic height function, as the trial
casts against) is sampled by ``_Raster``'s flat-index bilinear lookup, the same surface as
``Terrain.bilinear`` at a third of its cost.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TypeVar

import numpy as np

from gpnav.config import LidarConfig
from gpnav.grid import GridGeometry, rotation_rpy
from gpnav.ingest.scan import Scan
from gpnav.simulation.terrain import Terrain

BISECTION_STEPS = 12  # range resolution: the marching step / 2**12 (about 0.01 mm)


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

    def scan_at(
        self,
        terrain: Terrain,
        x: float,
        y: float,
        sensor_height_m: float,
        roll: float = 0.0,
        pitch: float = 0.0,
        yaw: float = 0.0,
        *,
        index: int = 0,
        stamp_ns: int = 0,
        rng: np.random.Generator | None = None,
        source: str = "simulated",
    ) -> Scan:
        """The ``Scan`` (with its pose) of the sensor ``sensor_height_m`` above the terrain at
        (x, y) m, turned by ``roll``, ``pitch`` and ``yaw`` (rad)."""
        ground = float(terrain.height(np.array(x), np.array(y)))
        position = np.array([x, y, ground + sensor_height_m])
        points, _ = self.cast(terrain, position, rotation_rpy(roll, pitch, yaw), rng=rng)
        return Scan(
            points=points,
            stamp_ns=stamp_ns,
            roll=roll,
            pitch=pitch,
            yaw=yaw,
            position=position,
            index=index,
            source=source,
        )

    def cast(
        self,
        terrain: Terrain,
        origin: np.ndarray,
        rotation: np.ndarray,
        rng: np.random.Generator | None = None,
        chunk: int = 512,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Points hit (N, 3) in the sensor frame and their ring numbers (N,).

        ``origin`` (3,) and ``rotation`` (3 x 3, sensor-to-fixed) give the sensor pose. Each ray
        is marched only over the ranges where it can meet the ground: between the heights of the
        highest and the lowest terrain within ``max_range_m`` of the sensor and, on a raster,
        within the bounds of ``_sector_windows``. The bounds are conservative, so the first
        marched sample below the ground, and the point, are those of a march over every range.
        """
        origin = np.asarray(origin, dtype=np.float64)
        world_dirs = self.directions @ rotation.T
        zmin, zmax = self._local_height_range(terrain, origin)
        xmin, xmax, ymin, ymax = terrain.bounds_xy
        reach = self.config.max_range_m
        # Rays can leave the terrain only where its border lies within range.
        near_border = not (
            xmin <= origin[0] - reach
            and origin[0] + reach <= xmax
            and ymin <= origin[1] - reach
            and origin[1] + reach <= ymax
        )
        t = self._ranges
        t_lo, t_hi = _ray_windows(world_dirs[:, 2], origin[2], zmin, zmax, t[0], t[-1])
        idx = np.flatnonzero(t_lo <= t_hi)
        t_lo, t_hi = t_lo[idx], t_hi[idx]
        if terrain.height_fn is None:  # the sectors of the rays that may meet the ground
            p_lo, p_hi = _sector_windows(terrain, origin, world_dirs[idx], reach)
            t_lo, t_hi = np.maximum(t_lo, p_lo), np.minimum(t_hi, p_hi)
            keep = t_lo <= t_hi
            idx, t_lo, t_hi = idx[keep], t_lo[keep], t_hi[keep]
        k_lo = np.maximum(np.searchsorted(t, t_lo, side="right") - 1, 0)
        k_hi = np.minimum(np.searchsorted(t, t_hi, side="left"), len(t) - 1)
        # Rays sorted by their window share a tight block of ranges, marched densely.
        order = np.lexsort((k_lo, k_hi))
        idx, k_lo, k_hi = idx[order], k_lo[order], k_hi[order]
        hit_t = np.full(len(world_dirs), np.nan)
        height = _height_function(terrain)
        found, brackets = [], []
        for start in range(0, len(idx), chunk):
            sel = slice(start, start + chunk)
            rays = idx[sel]
            c0, c1 = int(k_lo[sel].min()), int(k_hi[sel].max()) + 1
            tt = t[c0:c1]
            d = world_dirs[rays]
            px = origin[0] + d[:, None, 0] * tt[None, :]
            py = origin[1] + d[:, None, 1] * tt[None, :]
            pz = origin[2] + d[:, None, 2] * tt[None, :]
            below = pz <= height(px, py)
            if near_border:
                below &= terrain.inside(px, py)
            k = c0 + np.argmax(below, axis=1)
            rows = np.flatnonzero(below.any(axis=1) & (k > 0))
            found.append(rays[rows])
            brackets.append(k[rows])
        # the first crossings of all rays at once, refined by bisection
        rays = np.concatenate(found) if found else np.zeros(0, dtype=np.int64)
        k = np.concatenate(brackets) if brackets else np.zeros(0, dtype=np.int64)
        lo, hi = t[k - 1], t[k]
        dd = world_dirs[rays]
        for _ in range(BISECTION_STEPS):
            mid = 0.5 * (lo + hi)
            q = origin + dd * mid[:, None]
            under = q[:, 2] <= height(q[:, 0], q[:, 1])
            hi = np.where(under, mid, hi)
            lo = np.where(under, lo, mid)
        hit_t[rays] = 0.5 * (lo + hi)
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


SECTOR_BINS = 180  # azimuth sectors of _sector_windows (2 deg each)
RING_M = 0.5  # width of its rings of horizontal distance
BLOCK_CELLS = 4  # raster cells along a side of a block of _HeightBlocks


class _HeightBlocks:
    """The highest and lowest raster height of each block of ``BLOCK_CELLS`` x ``BLOCK_CELLS``
    cells (the blocks at the far border are partial), made once per raster."""

    def __init__(self, terrain: Terrain) -> None:
        g = terrain.geometry
        h, w = g.shape
        rows, cols = -(-h // BLOCK_CELLS), -(-w // BLOCK_CELLS)
        padded = np.full((rows * BLOCK_CELLS, cols * BLOCK_CELLS), np.nan)
        padded[:h, :w] = terrain.heights
        tiles = padded.reshape(rows, BLOCK_CELLS, cols, BLOCK_CELLS)
        self.zmax = np.nanmax(tiles, axis=(1, 3))
        self.zmin = np.nanmin(tiles, axis=(1, 3))
        side = BLOCK_CELLS * g.resolution_m
        # a block's centre: the middle of its cells' centres (cell (r, c) is centred at
        # origin + (c, r) * resolution)
        centre = g.resolution_m * (BLOCK_CELLS - 1) / 2
        self.x0, self.y0 = g.origin_xy[0] + centre, g.origin_xy[1] + centre
        self.side_m = side
        # a point's bilinear height uses cells within a cell diagonal of it; a block's cells
        # lie within half its cell-centre diagonal of its centre
        self.support_m = (BLOCK_CELLS - 1 + 2) / 2 * np.sqrt(2.0) * g.resolution_m * 1.01


def _sector_windows(
    terrain: Terrain, origin: np.ndarray, world_dirs: np.ndarray, reach_m: float
) -> tuple[np.ndarray, np.ndarray]:
    """Per ray, a range interval (m) outside which it cannot first meet a raster terrain's
    bilinear surface: the heights that can lie under each (azimuth sector, distance ring) are
    bounded by the blocks of cells (``_HeightBlocks``) whose bilinear support (a cell diagonal
    around their cells) reaches into it. The ray may meet the ground from the first ring where
    its lowest point is under the ring's highest block, and surely has by the end of the first
    ring where it is under the lowest one."""
    blocks = _blocks(terrain)
    side = blocks.side_m
    margin = reach_m + blocks.support_m
    lo = np.floor((origin[:2] - margin - (blocks.x0, blocks.y0)) / side).astype(np.int64)
    hi = np.ceil((origin[:2] + margin - (blocks.x0, blocks.y0)) / side).astype(np.int64)
    r0, c0 = max(lo[1], 0), max(lo[0], 0)
    r1, c1 = min(hi[1] + 1, blocks.zmax.shape[0]), min(hi[0] + 1, blocks.zmax.shape[1])
    n_rays = len(world_dirs)
    rings = int(np.ceil(reach_m / RING_M)) + 1
    if r1 <= r0 or c1 <= c0:
        return np.full(n_rays, np.inf), np.full(n_rays, -np.inf)
    z_hi = blocks.zmax[r0:r1, c0:c1].ravel()
    z_lo = blocks.zmin[r0:r1, c0:c1].ravel()
    cols, rows = np.meshgrid(np.arange(c0, c1), np.arange(r0, r1))
    dx = (blocks.x0 + cols.ravel() * side) - origin[0]
    dy = (blocks.y0 + rows.ravel() * side) - origin[1]
    rho = np.hypot(dx, dy)
    support = blocks.support_m
    # Distance rings each block's support touches.
    k0 = np.clip(np.floor((rho - support) / RING_M), 0, rings - 1).astype(np.int64)
    k1 = np.clip(np.floor((rho + support) / RING_M), 0, rings - 1).astype(np.int64)
    # Sectors: the block's azimuth +- the angle its support subtends (all of them near the
    # sensor).
    width = 2 * np.pi / SECTOR_BINS
    az = np.arctan2(dy, dx)
    half = np.where(
        rho > support, np.arcsin(np.minimum(support / np.maximum(rho, 1e-9), 1.0)), np.pi
    )
    b0 = np.floor((az - half + np.pi) / width).astype(np.int64)
    b1 = np.floor((az + half + np.pi) / width).astype(np.int64)
    span_b = np.minimum(b1 - b0 + 1, SECTOR_BINS)
    span_k = k1 - k0 + 1
    count = span_b * span_k
    block = np.repeat(np.arange(z_hi.size), count)
    offset = np.arange(block.size) - np.repeat(np.cumsum(count) - count, count)
    sector = (b0[block] + offset // span_k[block]) % SECTOR_BINS
    ring = k0[block] + offset % span_k[block]
    flat = sector * rings + ring
    zmax = np.full(SECTOR_BINS * rings, -np.inf)
    zmin = np.full(SECTOR_BINS * rings, np.inf)
    np.maximum.at(zmax, flat, z_hi[block])
    np.minimum.at(zmin, flat, z_lo[block])
    zmax, zmin = zmax.reshape(SECTOR_BINS, rings), zmin.reshape(SECTOR_BINS, rings)
    # Each ray's height at the ring borders (horizontal distance k * RING_M).
    horizontal = np.hypot(world_dirs[:, 0], world_dirs[:, 1])
    ray_sector = np.floor((np.arctan2(world_dirs[:, 1], world_dirs[:, 0]) + np.pi) / width)
    ray_sector = np.clip(ray_sector.astype(np.int64), 0, SECTOR_BINS - 1)
    with np.errstate(divide="ignore", invalid="ignore"):
        t_border = np.arange(rings + 1)[None, :] * RING_M / horizontal[:, None]  # (rays, rings+1)
    t_border = np.where(np.isfinite(t_border), t_border, np.inf)
    t_border[:, 0] = 0.0
    dz = world_dirs[:, 2:3]
    z_border = origin[2] + dz * np.where(np.isinf(t_border), 0.0, t_border)
    # A vertical ray never reaches the next ring: its height there is +-inf (or its own).
    far = np.where(dz == 0, origin[2], np.copysign(np.inf, dz))
    z_border = np.where(np.isinf(t_border), far, z_border)
    low = np.minimum(z_border[:, :-1], z_border[:, 1:])  # the ray's lowest point in each ring
    ring_max, ring_min = zmax[ray_sector], zmin[ray_sector]
    may = low <= ring_max
    sure = low < ring_min
    first_may = np.where(may.any(axis=1), np.argmax(may, axis=1), rings)
    first_sure = np.where(sure.any(axis=1), np.argmax(sure, axis=1), rings)
    rows_i = np.arange(n_rays)
    t_lo = np.where(first_may < rings, t_border[rows_i, np.minimum(first_may, rings - 1)], np.inf)
    t_hi = np.where(
        first_sure < rings, t_border[rows_i, np.minimum(first_sure, rings - 1) + 1], np.inf
    )
    return t_lo, t_hi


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


class _Raster:
    """Bilinear heights of a raster terrain (clamped at its border, as ``Terrain.bilinear``) by
    flat indexing into a copy padded with its edge values."""

    def __init__(self, terrain: Terrain) -> None:
        g = terrain.geometry
        self.x0, self.y0 = g.origin_xy
        self.inv = 1.0 / g.resolution_m
        self.h, self.w = g.shape
        self.flat = np.pad(terrain.heights, ((0, 1), (0, 1)), mode="edge").ravel()
        self.stride = self.w + 1

    def __call__(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        fc = np.clip((x - self.x0) * self.inv, 0, self.w - 1)
        fr = np.clip((y - self.y0) * self.inv, 0, self.h - 1)
        c0 = fc.astype(np.int64)
        r0 = fr.astype(np.int64)
        tc = fc - c0
        tr = fr - r0
        i = r0 * self.stride + c0
        z = self.flat
        top = z[i] + (z[i + 1] - z[i]) * tc
        bottom = z[i + self.stride] + (z[i + self.stride + 1] - z[i + self.stride]) * tc
        return top + (bottom - top) * tr


def _height_function(terrain: Terrain) -> Callable[[np.ndarray, np.ndarray], np.ndarray]:
    """The terrain's height function; for a raster, a ``_Raster`` of it, kept for the next scan
    of the same heights."""
    if terrain.height_fn is not None:
        return terrain.height
    return _kept(_LAST_RASTER, terrain, _Raster)


def _blocks(terrain: Terrain) -> _HeightBlocks:
    """The ``_HeightBlocks`` of a raster terrain, kept for the next scan of the same heights."""
    return _kept(_LAST_BLOCKS, terrain, _HeightBlocks)


_Made = TypeVar("_Made")


def _kept(
    cache: list[tuple[np.ndarray, GridGeometry, _Made]],
    terrain: Terrain,
    make: Callable[[Terrain], _Made],
) -> _Made:
    """``make(terrain)``, kept in ``cache`` for the next call on the same heights (the same
    array) and geometry."""
    if cache and cache[0][0] is terrain.heights and cache[0][1] == terrain.geometry:
        return cache[0][2]
    made = make(terrain)
    cache[:] = [(terrain.heights, terrain.geometry, made)]
    return made


_LAST_RASTER: list[tuple[np.ndarray, GridGeometry, _Raster]] = []
_LAST_BLOCKS: list[tuple[np.ndarray, GridGeometry, _HeightBlocks]] = []
