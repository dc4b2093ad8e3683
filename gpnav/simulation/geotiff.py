"""GeoTIFF DEMs (tifffile) as terrains.

- **Geotransform.** Cell size and origin from ``ModelPixelScale`` with ``ModelTiepoint``, or from
  an axis-aligned ``ModelTransformation``; the tiepoint is a pixel's corner (``PixelIsArea``, the
  default) or its centre (``PixelIsPoint``, ``GTRasterTypeGeoKey`` 2). Pixels must be square.
- **Nodata.** ``GDAL_NODATA`` and non-finite cells are holes, filled by the surface through the
  cells around them (``gpnav.simulation.dtm.fill_holes``).
- **Units** from the GeoKeys (``gpnav.simulation.crs``), metres without them.
- **Centring.** A raster far from the origin is centred on its bounding box's centre
  (``dtm.centring_offset``); the terrain's ``source`` records the offset.

A TIFF without a geotransform is a plain image: it needs ``cell_size_m``, and is centred.
"""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Any

import numpy as np

from gpnav.errors import InputError, first_line
from gpnav.grid import GridGeometry
from gpnav.simulation.crs import Units, parse_geokey_directory, units_from_geokeys
from gpnav.simulation.dtm import MAX_CELLS, centring_offset, fill_holes
from gpnav.simulation.terrain import Terrain

PIXEL_SCALE, TIEPOINT, TRANSFORMATION = 33550, 33922, 34264
GEOKEYS, GEO_DOUBLES, GDAL_NODATA = 34735, 34736, 42113
RASTER_TYPE, PIXEL_IS_POINT = 1025, 2


def _read(path: Path) -> tuple[np.ndarray, dict[int, Any]]:
    """The first image's heights and its tags; its size is checked before it is decoded."""
    import tifffile

    tifffile_log = logging.getLogger("tifffile")  # it logs what it skips; the error says it once
    level, tifffile_log.level = tifffile_log.level, logging.CRITICAL
    try:
        with tifffile.TiffFile(path) as tif:
            if not tif.pages:
                raise InputError("no image in the TIFF", path)
            page = tif.pages.first
            cells = int(np.prod(page.shape[:2]))
            if cells > MAX_CELLS:
                raise InputError(
                    f"an image of {page.shape[0]} x {page.shape[1]} pixels (at most {MAX_CELLS:,})",
                    path,
                )
            tags = {tag.code: tag.value for tag in page.tags}
            data = page.asarray()
    except InputError:
        raise
    except Exception as exc:  # tifffile's TiffFileError, codec and OS errors of a damaged file
        raise InputError(f"cannot read TIFF ({first_line(exc)})", path) from None
    finally:
        tifffile_log.level = level
    data = np.squeeze(data)
    if data.ndim != 2:
        raise InputError(f"a DEM has one band of 2-D heights, got an array {data.shape}", path)
    if data.dtype.kind not in "iuf":
        raise InputError(f"heights must be numbers, got {data.dtype}", path)
    return data, tags


def _geotransform(
    tags: dict[int, Any], raster_type: int, path: Path
) -> tuple[float, float, float, bool]:
    """(cell, x, y, north_up) in file units: the pixel size, the centre of pixel (row 0,
    column 0), and whether y falls down the rows (row 0 the northern edge)."""
    if TRANSFORMATION in tags:
        m = np.asarray(tags[TRANSFORMATION], float).reshape(4, 4)
        if m[0, 1] != 0 or m[1, 0] != 0:
            raise InputError("a rotated or sheared ModelTransformation is not supported", path)
        sx, sy, x0, y0 = m[0, 0], -m[1, 1], m[0, 3], m[1, 3]
    elif PIXEL_SCALE in tags and TIEPOINT in tags:
        scale, tie = np.asarray(tags[PIXEL_SCALE], float), np.asarray(tags[TIEPOINT], float)
        if len(scale) < 2 or len(tie) < 6:
            raise InputError("malformed ModelPixelScale or ModelTiepoint", path)
        sx, sy = scale[0], scale[1]
        x0, y0 = tie[3] - tie[0] * sx, tie[4] + tie[1] * sy
    else:
        raise InputError("no geotransform", path)
    if not (np.isfinite([sx, sy, x0, y0]).all() and sx > 0 and sy != 0):
        raise InputError(f"bad geotransform: pixel size {sx:g} x {sy:g}", path)
    if abs(abs(sy) - sx) > 1e-6 * sx:
        raise InputError(f"pixels must be square, got {sx:g} x {abs(sy):g}", path)
    half = 0.0 if raster_type == PIXEL_IS_POINT else 0.5
    return float(sx), float(x0 + half * sx), float(y0 - half * sy), bool(sy > 0)


def geotiff_terrain(path: Path, cell_size_m: float | None = None) -> Terrain:
    """The DEM in the GeoTIFF at ``path`` (module docstring)."""
    data, tags = _read(path)
    keys, doubles = parse_geokey_directory(
        list(tags.get(GEOKEYS, ())), list(tags.get(GEO_DOUBLES, ()))
    )
    try:
        units = units_from_geokeys(keys, doubles) if keys else Units()
    except InputError as exc:
        raise InputError(str(exc), path) from None
    heights = data.astype(np.float64)
    valid = np.isfinite(heights)
    nodata = str(tags.get(GDAL_NODATA, "")).strip("\0 ")
    if nodata:
        try:
            valid &= heights != float(nodata)
        except ValueError:
            raise InputError(f"GDAL_NODATA {nodata!r} is not a number", path) from None
    h, w = heights.shape
    if TRANSFORMATION in tags or PIXEL_SCALE in tags:
        cell, x0, y0, north_up = _geotransform(tags, keys.get(RASTER_TYPE, 1), path)
        cell_m = cell * units.horizontal_m
        lo = np.array([x0, y0 - (h - 1) * cell if north_up else y0]) * units.horizontal_m
        if north_up:
            heights, valid = np.flipud(heights), np.flipud(valid)
        offset = centring_offset(lo, lo + np.array([(w - 1) * cell_m, (h - 1) * cell_m]))
        origin = lo - offset
    elif cell_size_m is not None:
        cell_m = float(cell_size_m)
        offset = np.zeros(2)
        origin = np.array([-(w - 1) / 2 * cell_m, -(h - 1) / 2 * cell_m])
        heights, valid = np.flipud(heights), np.flipud(valid)
    else:
        raise InputError(
            "a TIFF without a geotransform needs its cell size (--terrain-resolution)", path
        )
    if min(h, w) < 2:
        raise InputError(f"heights must be at least 2 x 2, got {heights.shape}", path)
    geometry = GridGeometry((h, w), (float(origin[0]), float(origin[1])), cell_m)
    holes = int((~valid).sum())
    try:
        heights = fill_holes(heights, valid, geometry) * units.vertical_m
    except InputError as exc:
        raise InputError(str(exc), path) from None
    source = {
        "kind": "GeoTIFF" if TRANSFORMATION in tags or PIXEL_SCALE in tags else "TIFF",
        "surface": f"raster {h} x {w}, {holes:,} nodata cells filled",
        "units": units.describe(),
        "cell_size_m": cell_m,
        "offset_m": offset.tolist(),
    }
    return Terrain(heights, geometry, path.stem, source=source)
