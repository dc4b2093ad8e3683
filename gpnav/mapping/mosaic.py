"""The mosaic: every posed local map of a run fused into one world-frame map.

Each frame lives in its levelled sensor frame (``gpnav.mapping.pipeline``): a cell at map
(x, y) with elevation e lies at world ``map_to_world_xy((x, y), pose)`` and height
``pose[2] + e``. For every world cell, each frame that covers it gives an estimate ``z_k`` with
the GP's variance ``s_k^2`` (bilinear in the frame's grid); they are fused by inverse-variance
weighting,

    w_k = 1 / s_k^2,   z = sum_k w_k z_k / sum_k w_k,   s^2 = 1 / sum_k w_k,

so a cell seen well by one frame keeps that frame's height and is not blurred by a worse view
from another (a view with 10 x the standard deviation gets 1 % of the weight). The fused variance
treats the frames' errors as independent, which overlapping scans are not quite: read it as a
lower bound. Traversability is fused with the same weights (its step-height term is relative
to each frame's robot height, so it is not recomputed on the fused surface), then the
uncertainty mask sets tau = 1 where the fused sigma exceeds sigma_crit. Cells no frame covers are
NaN with count 0.

File format (``mosaic.npz``): float32 H x W ``elevation`` (world z, m), ``variance`` (m^2),
``traversability``; int32 ``count`` (frames fused per cell); ``origin`` (world x, y of the centre
of cell (0, 0), m), ``resolution`` (m), ``stamp_ns`` (the newest fused frame's), ``frames``
(indices fused), ``sigma_crit_m`` and ``gpnav_version``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from gpnav import __version__
from gpnav.atomic import write_npz
from gpnav.config import RobotProfile
from gpnav.errors import InputError
from gpnav.grid import GridGeometry, map_to_world_xy, world_to_map_xy
from gpnav.mapping.local_map import LocalMap, NamedLayers
from gpnav.npzfile import load_npz

MOSAIC_LAYERS = ("elevation", "variance", "traversability")
MIN_VARIANCE_M2 = 1e-8  # a floor, so that a zero variance cannot take an infinite weight


@dataclass
class Mosaic(NamedLayers):
    """Fused world-frame layers on ``geometry`` (module docstring)."""

    geometry: GridGeometry
    layers: dict[str, np.ndarray]
    count: np.ndarray
    stamp_ns: int = 0
    frames: list[int] = field(default_factory=list)
    sigma_crit_m: float = RobotProfile().sigma_crit_m

    def save(self, path: str | Path) -> None:
        """Write atomically as ``mosaic.npz``."""
        write_npz(
            path,
            **{k: np.asarray(v, dtype=np.float32) for k, v in self.layers.items()},
            count=np.asarray(self.count, dtype=np.int32),
            origin=np.asarray(self.geometry.origin_xy, dtype=np.float64),
            resolution=np.float64(self.geometry.resolution_m),
            stamp_ns=np.int64(self.stamp_ns),
            frames=np.asarray(self.frames, dtype=np.int64),
            sigma_crit_m=np.float64(self.sigma_crit_m),
            gpnav_version=__version__,
        )

    @classmethod
    def load(cls, path: str | Path) -> Mosaic:
        """Read a file written by ``save``; anything else is an ``InputError``."""
        path = Path(path)
        if not path.is_file():
            raise InputError("no such file", path)
        data = load_npz(path)  # a damaged archive is an InputError naming the file
        missing = [k for k in (*MOSAIC_LAYERS, "count", "origin", "resolution") if k not in data]
        if missing:
            raise InputError(f"not a gpnav mosaic file (missing {', '.join(missing)})", path)
        shape = data["elevation"].shape
        if len(shape) != 2 or any(data[k].shape != shape for k in (*MOSAIC_LAYERS, "count")):
            raise InputError("not a gpnav mosaic file (layers of different shapes)", path)
        origin = tuple(float(v) for v in data["origin"])
        geometry = GridGeometry((int(shape[0]), int(shape[1])), origin, float(data["resolution"]))
        return cls(
            geometry=geometry,
            layers={k: data[k] for k in MOSAIC_LAYERS},
            count=data["count"],
            stamp_ns=int(data.get("stamp_ns", 0)),
            frames=[int(v) for v in data.get("frames", [])],
            sigma_crit_m=float(data.get("sigma_crit_m", RobotProfile().sigma_crit_m)),
        )


MAX_MOSAIC_CELLS = 25_000_000  # 5000 x 5000 cells: 100 MB a float32 layer


def _world_geometry(maps: list[LocalMap], resolution_m: float) -> GridGeometry:
    """The smallest grid at ``resolution_m`` (cells on multiples of it) covering every frame."""
    corners = []
    for m in maps:
        xmin, xmax, ymin, ymax = m.geometry.extent_m
        box = np.array([[xmin, ymin], [xmin, ymax], [xmax, ymin], [xmax, ymax]])
        corners.append(map_to_world_xy(box, m.pose))
    pts = np.concatenate(corners)
    lo = np.floor(pts.min(axis=0) / resolution_m) * resolution_m
    hi = np.ceil(pts.max(axis=0) / resolution_m) * resolution_m
    w, h = (int(v) for v in np.rint((hi - lo) / resolution_m) + 1)
    if w * h > MAX_MOSAIC_CELLS:
        raise InputError(
            f"a mosaic of {h} x {w} cells at {resolution_m:g} m (at most {MAX_MOSAIC_CELLS:,} "
            "cells): the frames' poses are too far apart for this resolution"
        )
    return GridGeometry((h, w), (float(lo[0]), float(lo[1])), resolution_m)


def _sample(m: LocalMap, xy_map: np.ndarray) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Bilinear samples of the frame's layers at map-frame points (n, 2): (inside, layers)."""
    g = m.geometry
    fx = (xy_map[:, 0] - g.origin_xy[0]) / g.resolution_m
    fy = (xy_map[:, 1] - g.origin_xy[1]) / g.resolution_m
    inside = (fx >= 0) & (fx <= g.width - 1) & (fy >= 0) & (fy <= g.height - 1)
    fx, fy = fx[inside], fy[inside]
    c0 = np.clip(np.floor(fx).astype(np.int64), 0, g.width - 2)
    r0 = np.clip(np.floor(fy).astype(np.int64), 0, g.height - 2)
    ax, ay = fx - c0, fy - r0
    out = {}
    for name in MOSAIC_LAYERS:
        a = np.asarray(m.layers[name], dtype=np.float64)
        out[name] = (
            a[r0, c0] * (1 - ax) * (1 - ay)
            + a[r0, c0 + 1] * ax * (1 - ay)
            + a[r0 + 1, c0] * (1 - ax) * ay
            + a[r0 + 1, c0 + 1] * ax * ay
        )
    return inside, out


def fuse_maps(maps: list[LocalMap], resolution_m: float | None = None) -> Mosaic:
    """Fuse posed local maps into one world-frame ``Mosaic`` (module docstring).

    ``resolution_m`` defaults to the first frame's. ``InputError`` when a frame has no pose."""
    if not maps:
        raise InputError("no map frames to fuse")
    for m in maps:
        if m.pose is None:
            raise InputError(
                f"frame {m.frame_index} has no pose; a mosaic needs the pose of every frame"
            )
    res = float(resolution_m) if resolution_m is not None else maps[0].geometry.resolution_m
    if not (np.isfinite(res) and res > 0):
        raise InputError(f"mosaic resolution must be positive, got {resolution_m}")
    world = _world_geometry(maps, res)
    weight = np.zeros(world.shape)
    sums = {name: np.zeros(world.shape) for name in ("elevation", "traversability")}
    count = np.zeros(world.shape, dtype=np.int32)
    sigma_crit = RobotProfile().sigma_crit_m
    for m in maps:
        sigma_crit = float(m.config.get("robot", {}).get("sigma_crit_m", sigma_crit))
        xmin, xmax, ymin, ymax = m.geometry.extent_m
        box = np.array([[xmin, ymin], [xmin, ymax], [xmax, ymin], [xmax, ymax]])
        rc = world.world_to_cell(map_to_world_xy(box, m.pose))
        r_lo, c_lo = np.maximum(rc.min(axis=0), 0)
        r_hi, c_hi = np.minimum(rc.max(axis=0) + 1, world.shape)
        rows, cols = np.mgrid[r_lo:r_hi, c_lo:c_hi]
        rows, cols = rows.ravel(), cols.ravel()
        xy_world = world.cell_to_world(np.stack([rows, cols], axis=-1))
        inside, s = _sample(m, world_to_map_xy(xy_world, m.pose))
        rows, cols = rows[inside], cols[inside]
        ok = np.isfinite(s["elevation"]) & np.isfinite(s["variance"])
        rows, cols = rows[ok], cols[ok]
        w = 1.0 / np.maximum(s["variance"][ok], MIN_VARIANCE_M2)
        weight[rows, cols] += w
        sums["elevation"][rows, cols] += w * (s["elevation"][ok] + m.pose[2])
        sums["traversability"][rows, cols] += w * s["traversability"][ok]
        count[rows, cols] += 1
    seen = count > 0
    with np.errstate(invalid="ignore", divide="ignore"):
        elevation = np.where(seen, sums["elevation"] / weight, np.nan)
        variance = np.where(seen, 1.0 / weight, np.nan)
        tau = np.where(seen, sums["traversability"] / weight, np.nan)
    tau = np.where(seen & (np.sqrt(variance) > sigma_crit), 1.0, tau)
    return Mosaic(
        geometry=world,
        layers={"elevation": elevation, "variance": variance, "traversability": tau},
        count=count,
        stamp_ns=max(int(m.stamp_ns) for m in maps),
        frames=[int(m.frame_index) for m in maps],
        sigma_crit_m=sigma_crit,
    )
