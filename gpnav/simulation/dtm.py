"""Terrain rasters from geo-referenced data: surfaces through points, filled holes, centring.

Shared by the LAS/LAZ and GeoTIFF readers. A surface through scattered points is their Delaunay
triangulation, linear inside its hull (scipy's ``LinearNDInterpolator``) and the nearest point's
height outside it: at 10 returns a square metre most 0.1 m cells hold none, and a nearest fill
would terrace the ground.

Coordinates far from the origin (UTM, state plane: the bounding box's centre more than
``FAR_M`` from it) are centred: the terrain frame is the file's frame less ``offset_m``, the
centre of the bounding box rounded to whole metres, so trial coordinates map back by adding it.
"""

from __future__ import annotations

import numpy as np

from gpnav.errors import InputError
from gpnav.grid import GridGeometry

FAR_M = 1000.0
MAX_CELLS = 25_000_000  # a 5,000 x 5,000 raster: 200 MB of heights, a PyBullet heightfield


def centring_offset(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """(x, y) to subtract from coordinates in ``lo``..``hi`` (m): the box's centre rounded to
    whole metres when it lies farther than ``FAR_M`` from the origin, else (0, 0)."""
    centre = (np.asarray(lo, float)[:2] + np.asarray(hi, float)[:2]) / 2
    return np.round(centre) if np.hypot(*centre) > FAR_M else np.zeros(2)


def grid_over(lo: np.ndarray, hi: np.ndarray, cell_m: float, what: str) -> GridGeometry:
    """The raster whose cell centres are the multiples of ``cell_m`` within ``lo``..``hi``."""
    first = np.ceil(np.asarray(lo[:2], float) / cell_m - 1e-9)
    last = np.floor(np.asarray(hi[:2], float) / cell_m + 1e-9)
    w, h = (last - first + 1).astype(np.int64)
    if min(w, h) < 2:
        raise InputError(f"{what} spans less than 2 cells of {cell_m:g} m in x or y")
    if w * h > MAX_CELLS:
        raise InputError(
            f"{what} would be a raster of {h} x {w} cells at {cell_m:g} m (at most "
            f"{MAX_CELLS:,}); give a larger cell size"
        )
    return GridGeometry(
        (int(h), int(w)), (float(first[0] * cell_m), float(first[1] * cell_m)), cell_m
    )


def surface_through(xyz: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Heights at the points (``x``, ``y``): linear over the Delaunay triangles of ``xyz``
    (N x 3), the nearest point's height outside their hull."""
    from scipy.interpolate import LinearNDInterpolator
    from scipy.spatial import QhullError, cKDTree

    where = np.stack([np.ravel(x), np.ravel(y)], axis=-1)
    heights = np.full(len(where), np.nan)
    if len(xyz) >= 3:
        try:
            heights = LinearNDInterpolator(xyz[:, :2], xyz[:, 2])(where)
        except QhullError:  # collinear or coincident points: no triangles
            pass
    outside = ~np.isfinite(heights)
    if outside.any():
        _, nearest = cKDTree(xyz[:, :2]).query(where[outside])
        heights[outside] = xyz[nearest, 2]
    return heights.reshape(np.shape(x))


def fill_holes(heights: np.ndarray, valid: np.ndarray, geometry: GridGeometry) -> np.ndarray:
    """``heights`` with its invalid cells filled by ``surface_through`` the valid cells that
    border them (linear across a hole, nearest beyond the border's hull)."""
    from scipy import ndimage

    if valid.all():
        return heights
    if not valid.any():
        raise InputError("holds no valid heights (every cell is nodata)")
    border = valid & ndimage.binary_dilation(~valid, structure=np.ones((3, 3), bool))
    xs, ys = geometry.cell_centres()
    xyz = np.stack([xs[border], ys[border], heights[border]], axis=-1)
    out = heights.copy()
    out[~valid] = surface_through(xyz, xs[~valid], ys[~valid])
    return out
