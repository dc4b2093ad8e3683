"""LAS, LAZ and GeoTIFF terrains from files the real writers made (laspy, tifffile): the ground
class or the lowest returns, units from the coordinate system, centring far from the origin,
nodata holes; damaged files refused in one line; `gpnav info` on them."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from terrain_files import US_FOOT, WKT_FTUS, ground_cloud, hills, write_geotiff, write_las
from typer.testing import CliRunner

from gpnav.errors import InputError
from gpnav.simulation.loaders import is_terrain_path, load_terrain
from gpnav_cli.main import app

UTM = (512_345.6, 4_321_987.4)  # m: a tile of UTM zone 33N
SIZE = (24.0, 16.0)


def _error_of(terrain, origin_m=(0.0, 0.0)) -> np.ndarray:
    """|read - true| heights (m) over the cells at least 1 m inside the tile."""
    xs, ys = terrain.geometry.cell_centres()
    off = np.asarray(terrain.source["offset_m"]) - np.asarray(origin_m)
    inner = (np.abs(xs + off[0]) < SIZE[0] / 2 - 1) & (np.abs(ys + off[1]) < SIZE[1] / 2 - 1)
    return np.abs(terrain.heights - hills(xs + off[0], ys + off[1]))[inner]


def test_a_classified_las_in_us_feet_far_from_the_origin(tmp_path: Path) -> None:
    xyz, classes = ground_cloud(SIZE, 8.0)
    origin = (1_000_000 * US_FOOT, 500_000 * US_FOOT)
    path = write_las(tmp_path / "ftus.las", xyz, classes, origin, US_FOOT, wkt=WKT_FTUS)
    t = load_terrain(path)
    s = t.source
    assert s["kind"] == "LAS" and s["surface"].startswith("ground returns (class 2)")
    assert s["units"]["horizontal"] == s["units"]["vertical"] == "US survey foot"
    assert s["units"]["horizontal_m"] == pytest.approx(US_FOOT, rel=1e-12)
    assert s["offset_m"] == pytest.approx(np.round(origin), abs=1.0)
    assert t.geometry.resolution_m == 0.1
    xmin, xmax, ymin, ymax = t.bounds_xy
    assert -12.5 < xmin < -11 and 11 < xmax < 12.5 and -8.5 < ymin < -7 and 7 < ymax < 8.5
    err = _error_of(t, origin)
    assert np.median(err) < 0.01 and err.max() < 0.08  # vegetation left out, ground triangulated


def test_an_unclassified_laz_in_metres_takes_the_lowest_return(tmp_path: Path) -> None:
    xyz, _ = ground_cloud(SIZE, 8.0)
    xyz[:, 2] = hills(xyz[:, 0], xyz[:, 1])  # bare ground, no class
    path = write_las(tmp_path / "utm.laz", xyz, None, UTM, geokeys={1024: 1, 3072: 32633})
    t = load_terrain(path, resolution_m=0.25)
    s = t.source
    assert s["kind"] == "LAZ" and s["surface"].startswith("lowest return per cell")
    assert s["units"]["horizontal"] == "metre" and s["units"]["crs"] == "EPSG:32633"
    assert t.geometry.resolution_m == 0.25
    assert np.median(_error_of(t, UTM)) < 0.01


def test_geokeys_in_international_feet_with_metre_heights(tmp_path: Path) -> None:
    xyz, classes = ground_cloud(SIZE, 4.0, seed=2)
    path = tmp_path / "ft.las"
    write_las(path, xyz, classes, unit_m=0.3048, geokeys={1024: 1, 3076: 9002, 4099: 9001})
    import laspy  # heights in metres: rewrite z unscaled, as the file declares

    las = laspy.read(path)
    las.z = xyz[:, 2]
    las.write(path)
    t = load_terrain(path)
    u = t.source["units"]
    assert (u["horizontal"], u["vertical"], u["source"]) == ("foot", "metre", "GeoKeys")
    assert t.source["offset_m"] == [0.0, 0.0]  # near the origin: not centred
    assert np.median(_error_of(t)) < 0.01


def test_a_geotiff_with_geotags_and_nodata(tmp_path: Path) -> None:
    cell, h, w = 0.5, 32, 48
    corner = (UTM[0] - w * cell / 2, UTM[1] + h * cell / 2)  # upper-left pixel corner
    rows, cols = np.mgrid[0:h, 0:w]
    x = (cols + 0.5) * cell - w * cell / 2  # local m, pixel centres
    y = h * cell / 2 - (rows + 0.5) * cell
    heights = hills(x, y)
    heights[10:14, 20:26] = -9999.0  # a hole
    path = write_geotiff(tmp_path / "dem.tif", heights, corner, cell, {3072: 32633}, -9999.0)
    t = load_terrain(path)
    s = t.source
    assert s["kind"] == "GeoTIFF" and "24 nodata cells filled" in s["surface"]
    assert s["units"]["horizontal"] == "metre" and s["cell_size_m"] == cell
    assert t.geometry.shape == (h, w)
    xs, ys = t.geometry.cell_centres()
    off = np.asarray(s["offset_m"]) - np.asarray(UTM)
    truth = hills(xs + off[0], ys + off[1])
    err = np.abs(t.heights - truth)
    hole = np.zeros((h, w), bool)
    hole[h - 14 : h - 10, 20:26] = True  # the hole's rows, north-up flipped
    assert err[~hole].max() < 1e-6 and err[hole].max() < 0.03  # filled linearly across
    assert is_terrain_path(path)


@pytest.mark.parametrize(
    ("compression", "tile"), [("lzw", None), ("deflate", (16, 16)), ("zstd", None)]
)
def test_a_compressed_geotiff_reads_as_the_plain_one(
    tmp_path: Path, compression: str, tile: tuple[int, int] | None
) -> None:
    """DEMs as GDAL writes them with COMPRESS=LZW/DEFLATE/ZSTD (and TILED): the same terrain."""
    heights = hills(*np.meshgrid(np.arange(48) * 0.5, np.arange(32) * 0.5))
    plain = load_terrain(write_geotiff(tmp_path / "plain.tif", heights, (0.0, 16.0), 0.5))
    packed = write_geotiff(
        tmp_path / f"{compression}.tif",
        heights,
        (0.0, 16.0),
        0.5,
        compression=compression,
        tile=tile,
    )
    t = load_terrain(packed)
    assert np.array_equal(t.heights, plain.heights) and t.geometry == plain.geometry


def test_a_geotiff_too_large_is_refused_before_it_is_decoded(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    path = write_geotiff(tmp_path / "big.tif", np.zeros((40, 50)), (0.0, 20.0), 0.5)
    monkeypatch.setattr("gpnav.simulation.geotiff.MAX_CELLS", 1999)
    with pytest.raises(InputError, match=r"big\.tif: an image of 40 x 50 pixels \(at most 1,999\)"):
        load_terrain(path)


def test_a_geotiff_in_us_feet_scales_cells_and_heights(tmp_path: Path) -> None:
    heights = np.add.outer(np.arange(10.0), np.arange(12.0))  # ft
    path = write_geotiff(tmp_path / "ft.tif", heights, (100.0, 200.0), 2.0, {3076: 9003})
    t = load_terrain(path)
    assert t.geometry.resolution_m == pytest.approx(2 * US_FOOT)
    assert t.heights.max() == pytest.approx(20 * US_FOOT, rel=1e-6)
    assert t.geometry.origin_xy == pytest.approx((101 * US_FOOT, (200 - 19) * US_FOOT))


@pytest.mark.parametrize("name", ["bad.las", "bad.laz", "bad.tif"])
def test_a_damaged_file_is_one_line_naming_it(tmp_path: Path, name: str) -> None:
    xyz, classes = ground_cloud((6.0, 6.0), 4.0)
    good = tmp_path / f"good{Path(name).suffix}"
    if name.endswith(".tif"):
        write_geotiff(good, np.zeros((8, 8)), (0.0, 8.0), 1.0)
    else:
        write_las(good, xyz, classes)
    data = good.read_bytes()
    path = tmp_path / name
    path.write_bytes(data[: len(data) // 2])
    with pytest.raises(InputError) as info:
        load_terrain(path)
    assert str(info.value).startswith(f"{path}: ") and "\n" not in str(info.value)
    result = CliRunner().invoke(app, ["info", str(path)])
    assert result.exit_code == 2 and result.stderr.count("\n") == 1, result.output


def test_info_on_a_las_prints_its_classes_units_and_the_oracle(tmp_path: Path) -> None:
    xyz, classes = ground_cloud(SIZE, 4.0)
    path = write_las(tmp_path / "tile.laz", xyz, classes, UTM, geokeys={3072: 32633})
    figure = tmp_path / "look.png"
    args = ["info", str(path), "--start", "-8,-4", "--goal", "8,4", "--figure", str(figure)]
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 0, result.output
    out = " ".join(result.stdout.split())
    assert f"{len(xyz):,} points" in out and "high vegetation" in out and "ground" in out
    assert "units metre" in out and "centred: file x, y = terrain x, y + (512346, 4321987) m" in out
    assert "start (-8, -4): safe" in out and "oracle: 17.9 m" in out
    assert figure.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    bad = CliRunner().invoke(app, ["info", str(path), "--start", "1,1"])
    assert bad.exit_code == 2 and "both --start" in bad.stderr


def test_npy_and_png_dems_through_the_trial_options(tmp_path: Path) -> None:
    np.save(tmp_path / "dem.npy", np.zeros((20, 20)))
    runner = CliRunner()
    base = ["trial", "--start", "0,0", "--goal", "1,1", "--n", "1", "--out", str(tmp_path / "o")]
    result = runner.invoke(app, [*base, "--terrain", str(tmp_path / "dem.npy")])
    assert result.exit_code == 2 and "needs its cell size (--terrain-resolution)" in result.stderr
    result = runner.invoke(app, [*base, "--terrain", "x.npy", "--terrain-resolution", "0"])
    assert result.exit_code == 2 and "--terrain-resolution" in result.stderr
    result = runner.invoke(app, ["info", str(tmp_path / "dem.npy"), "--terrain-resolution", "0.5"])
    assert result.exit_code == 0 and "20 x 20 cells of 0.5 m" in result.stdout, result.output
