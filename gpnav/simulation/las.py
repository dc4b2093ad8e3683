"""LAS and LAZ point clouds (laspy; lazrs decompresses LAZ) as terrains: a DTM raster.

- **Which returns.** A file that classifies its returns gives the ground class (2). Otherwise
  each cell's lowest return is kept, which keeps vegetation and roofs: classify ground first
  (PDAL, lasground) for a DTM of a wooded or built place. Withheld returns and the noise classes
  (7, 18) are dropped either way.
- **The surface.** One node a raster cell (the mean of its ground returns, or its lowest
  return), triangulated between the nodes and the nearest node outside their hull
  (``gpnav.simulation.dtm``), at ``cell_m`` (0.1 m by default).
- **Units** from the header's coordinate system (``gpnav.simulation.crs``), metres without one.
- **Centring.** A tile far from the origin is centred on the centre of its ground returns'
  bounding box (``dtm.centring_offset``); the terrain's ``source`` records the offset.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from gpnav.errors import InputError, first_line
from gpnav.simulation.crs import Units, parse_geokey_directory, units_from_geokeys, units_from_wkt
from gpnav.simulation.dtm import centring_offset, grid_over, surface_through
from gpnav.simulation.terrain import Terrain

GROUND, NOISE = 2, (7, 18)
CLASS_NAMES = {
    0: "never classified",
    1: "unassigned",
    2: "ground",
    3: "low vegetation",
    4: "medium vegetation",
    5: "high vegetation",
    6: "building",
    7: "low noise",
    9: "water",
    10: "rail",
    11: "road surface",
    17: "bridge deck",
    18: "high noise",
}


def read_las(path: Path) -> Any:
    """The whole file as a ``laspy.LasData``; one ``InputError`` line if laspy cannot read it."""
    import laspy

    try:
        return laspy.read(path)
    except Exception as exc:  # laspy's own errors, struct and value errors of a damaged file
        raise InputError(f"cannot read LAS/LAZ ({first_line(exc)})", path) from None


def las_units(las: Any, path: Path) -> Units:
    """The units of the file's coordinate system: its WKT VLR, else its GeoKeys, else metres."""
    from laspy.vlrs.known import GeoDoubleParamsVlr, GeoKeyDirectoryVlr, WktCoordinateSystemVlr

    vlrs = [*las.header.vlrs, *(getattr(las, "evlrs", None) or [])]
    try:
        for vlr in vlrs:
            if isinstance(vlr, WktCoordinateSystemVlr) and vlr.string.strip("\0 "):
                return units_from_wkt(vlr.string)
        directory = next((v for v in vlrs if isinstance(v, GeoKeyDirectoryVlr)), None)
        if directory is None:
            return Units()
        doubles = next((v.doubles for v in vlrs if isinstance(v, GeoDoubleParamsVlr)), None)
        keys = directory.geo_keys
        entries = [v for k in keys for v in (k.id, k.tiff_tag_location, k.count, k.value_offset)]
        shorts, dbl = parse_geokey_directory([1, 1, 0, len(keys), *entries], doubles)
        return units_from_geokeys(shorts, dbl)
    except ValueError as exc:
        raise InputError(f"unreadable coordinate system ({exc})", path) from None
    except InputError as exc:
        raise InputError(str(exc), path) from None


def _metres(las: Any, units: Units) -> np.ndarray:
    xyz = np.stack([np.asarray(las.x), np.asarray(las.y), np.asarray(las.z)], axis=-1)
    return xyz * np.array([units.horizontal_m, units.horizontal_m, units.vertical_m])


def las_terrain(path: Path, cell_m: float = 0.1) -> Terrain:
    """The DTM of the LAS/LAZ file at ``path`` on a ``cell_m`` raster (module docstring)."""
    las = read_las(path)
    units = las_units(las, path)
    total = int(len(las.points))
    if total == 0:
        raise InputError("holds no points", path)
    xyz = _metres(las, units)
    classes = np.asarray(las.classification, dtype=np.int64)
    keep = np.isfinite(xyz).all(axis=1) & ~np.isin(classes, NOISE)
    if "withheld" in las.point_format.dimension_names:
        keep &= ~np.asarray(las.withheld, dtype=bool)
    ground = keep & (classes == GROUND)
    use_ground = bool(ground.any())
    points = xyz[ground if use_ground else keep]
    if len(points) == 0:
        raise InputError("holds no usable returns (all withheld, noise or not finite)", path)
    lo, hi = points.min(axis=0), points.max(axis=0)
    offset = centring_offset(lo, hi)
    points[:, :2] -= offset
    geometry = grid_over(lo[:2] - offset, hi[:2] - offset, cell_m, f"{path}: the returns")
    nodes = _cell_nodes(points, geometry, lowest=not use_ground)
    xs, ys = geometry.cell_centres()
    heights = surface_through(nodes, xs, ys)
    surface = (
        f"ground returns (class 2): {len(points):,} of {total:,}"
        if use_ground
        else f"lowest return per cell (no ground class): {len(points):,} returns"
    )
    source = {
        "kind": path.suffix.lower().lstrip(".").upper(),
        "surface": surface,
        "units": units.describe(),
        "cell_size_m": cell_m,
        "offset_m": offset.tolist(),
        "nodes": int(len(nodes)),
        "file": _file_summary(las, units),
    }
    return Terrain(heights, geometry, path.stem, source=source)


def _cell_nodes(points: np.ndarray, geometry: Any, lowest: bool) -> np.ndarray:
    """One node a raster cell holding points: its lowest point, or the mean of its points."""
    rc = np.clip(geometry.world_to_cell(points[:, :2]), 0, np.array(geometry.shape) - 1)
    cell = rc[:, 0] * geometry.width + rc[:, 1]
    if lowest:
        order = np.lexsort((points[:, 2], cell))
        first = np.r_[True, np.diff(cell[order]) != 0]
        return points[order[first]]
    ids, inverse, counts = np.unique(cell, return_inverse=True, return_counts=True)
    sums = np.stack([np.bincount(inverse, points[:, k], len(ids)) for k in range(3)], axis=-1)
    return sums / counts[:, None]


def _file_summary(las: Any, units: Units) -> dict[str, Any]:
    """What ``gpnav info`` says of a LAS/LAZ file: version, point format and count, classes,
    extent (file units and m)."""
    classes, counts = np.unique(np.asarray(las.classification, dtype=np.int64), return_counts=True)
    header = las.header
    lo, hi = np.asarray(header.mins, float), np.asarray(header.maxs, float)
    scale = np.array([units.horizontal_m, units.horizontal_m, units.vertical_m])
    return {
        "version": str(header.version),
        "point_format": int(header.point_format.id),
        "points": int(len(las.points)),
        "classes": [
            {"class": int(c), "name": CLASS_NAMES.get(int(c), "other"), "points": int(n)}
            for c, n in zip(classes, counts, strict=True)
        ],
        "extent": {"min": lo.tolist(), "max": hi.tolist()},
        "extent_m": {"min": (lo * scale).tolist(), "max": (hi * scale).tolist()},
    }
