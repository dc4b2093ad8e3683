"""Terrain files written by the real writers, for the tests: LAS and LAZ by laspy (with a WKT or
GeoKeys coordinate system), GeoTIFFs by tifffile (geotags, GDAL nodata). Every file samples one
known surface, ``hills``, in metres, so a test compares what gpnav read with the truth."""

from __future__ import annotations

from pathlib import Path

import numpy as np

US_FOOT = 1200 / 3937
WKT_FTUS = (
    'COMPD_CS["NAD83 / Test (ftUS) + NAVD88 height (ftUS)",PROJCS["NAD83 / Test (ftUS)",'
    'GEOGCS["NAD83",DATUM["North_American_Datum_1983",SPHEROID["GRS 1980",6378137,'
    '298.257222101]],PRIMEM["Greenwich",0],UNIT["degree",0.0174532925199433]],'
    'PROJECTION["Lambert_Conformal_Conic_2SP"],UNIT["US survey foot",0.304800609601219,'
    'AUTHORITY["EPSG","9003"]],AXIS["Easting",EAST],AXIS["Northing",NORTH]],'
    'VERT_CS["NAVD88 height (ftUS)",VERT_DATUM["North American Vertical Datum 1988",2005],'
    'UNIT["US survey foot",0.304800609601219,AUTHORITY["EPSG","9003"]]]]'
)


def hills(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """The true ground (m) at local (x, y) in m: gentle, smooth hills."""
    return 0.6 * np.sin(x / 6.0) + 0.4 * np.cos(y / 5.0)


def ground_cloud(
    size_m: tuple[float, float], per_m2: float, seed: int = 0
) -> tuple[np.ndarray, np.ndarray]:
    """Returns (N x 3, local m) over ``size_m`` centred on (0, 0): ground on ``hills`` and, a
    quarter of them, vegetation 1-4 m above it; their ASPRS classes (2 ground, 5 vegetation)."""
    rng = np.random.default_rng(seed)
    n = int(size_m[0] * size_m[1] * per_m2)
    x = rng.uniform(-size_m[0] / 2, size_m[0] / 2, n)
    y = rng.uniform(-size_m[1] / 2, size_m[1] / 2, n)
    veg = rng.random(n) < 0.25
    z = hills(x, y) + veg * rng.uniform(1.0, 4.0, n)
    return np.stack([x, y, z], axis=-1), np.where(veg, 5, 2)


def write_las(
    path: Path,
    xyz_m: np.ndarray,
    classes: np.ndarray | None,
    origin_m: tuple[float, float] = (0.0, 0.0),
    unit_m: float = 1.0,
    wkt: str | None = None,
    geokeys: dict[int, int] | None = None,
) -> Path:
    """A LAS (or, by suffix, LAZ) file of ``xyz_m`` shifted by ``origin_m``, in units of
    ``unit_m`` metres, with a WKT (LAS 1.4, point format 6) or GeoKeys (LAS 1.2, format 3)."""
    import laspy
    from laspy.vlrs.known import GeoKeyDirectoryVlr, GeoKeyEntryStruct, WktCoordinateSystemVlr

    header = laspy.LasHeader(point_format=6 if wkt else 3, version="1.4" if wkt else "1.2")
    xyz = (xyz_m + np.array([*origin_m, 0.0])) / unit_m
    header.offsets = np.floor(xyz.min(axis=0))
    header.scales = [0.001, 0.001, 0.001]
    if wkt:
        header.global_encoding.wkt = True
        header.vlrs.append(WktCoordinateSystemVlr(wkt))
    if geokeys:
        vlr = GeoKeyDirectoryVlr()
        vlr.geo_keys_header.key_directory_version = 1
        vlr.geo_keys_header.key_revision = 1
        vlr.geo_keys_header.number_of_keys = len(geokeys)
        vlr.geo_keys = []
        for key, value in sorted(geokeys.items()):
            entry = GeoKeyEntryStruct()
            entry.id, entry.tiff_tag_location, entry.count, entry.value_offset = key, 0, 1, value
            vlr.geo_keys.append(entry)
        header.vlrs.append(vlr)
    las = laspy.LasData(header)
    las.x, las.y, las.z = xyz.T
    if classes is not None:
        las.classification = classes.astype(np.uint8)
    las.write(path)
    return path


def write_geotiff(
    path: Path,
    heights: np.ndarray,
    corner: tuple[float, float],
    cell: float,
    geokeys: dict[int, int] | None = None,
    nodata: float | None = None,
    compression: str | None = None,
    tile: tuple[int, int] | None = None,
) -> Path:
    """A north-up GeoTIFF (row 0 the northern edge) of ``heights`` (float32), its upper-left
    pixel corner at ``corner``, ``cell`` units a pixel, with GeoKeys and GDAL_NODATA;
    ``compression`` and ``tile`` as tifffile takes them (GDAL's ``COMPRESS``, ``TILED``)."""
    import tifffile

    tags = [
        (33550, "d", 3, (cell, cell, 0.0), False),
        (33922, "d", 6, (0.0, 0.0, 0.0, corner[0], corner[1], 0.0), False),
    ]
    keys = {1024: 1, 1025: 1, **(geokeys or {})}
    directory = [1, 1, 0, len(keys)]
    for key, value in sorted(keys.items()):
        directory += [key, 0, 1, value]
    tags.append((34735, "H", len(directory), tuple(directory), False))
    if nodata is not None:
        tags.append((42113, "s", 0, f"{nodata:g}", False))
    tifffile.imwrite(
        path, heights.astype(np.float32), extratags=tags, compression=compression, tile=tile
    )
    return path


def write_examples(folder: Path) -> list[Path]:
    """The files of docs/terrains.md's example: a classified LAS tile in UTM zone 33N, the same
    as an unclassified LAZ in US survey feet, and a GeoTIFF DEM with a nodata hole."""
    folder.mkdir(parents=True, exist_ok=True)
    utm = (512_345.6, 4_321_987.4)
    xyz, classes = ground_cloud((20.0, 14.0), 6.0)
    las = write_las(folder / "tile.las", xyz, classes, utm, geokeys={3072: 32633})
    laz = write_las(folder / "tile_ftus.laz", xyz, classes, utm, US_FOOT, wkt=WKT_FTUS)
    cell, h, w = 0.5, 28, 40
    rows, cols = np.mgrid[0:h, 0:w]
    heights = hills((cols + 0.5) * cell - w * cell / 2, h * cell / 2 - (rows + 0.5) * cell)
    heights[10:13, 15:19] = -9999.0
    corner = (utm[0] - w * cell / 2, utm[1] + h * cell / 2)
    tif = write_geotiff(folder / "dem.tif", heights, corner, cell, {3072: 32633}, -9999.0)
    return [las, laz, tif]


if __name__ == "__main__":
    import sys

    for written in write_examples(Path(sys.argv[1] if len(sys.argv) > 1 else "terrains")):
        print(written)
