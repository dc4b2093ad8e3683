"""`gpnav map --terrain`: every posed frame scored against the true surface, in summary.json
and in the report."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from gpnav.evaluation.map_truth import score_frame
from gpnav.grid import GridGeometry, map_to_world_xy
from gpnav.ingest.scan import Scan
from gpnav.ingest.writers import write_npz_scan
from gpnav.mapping.local_map import LAYERS, LocalMap
from gpnav.simulation.sample import sample_terrain
from gpnav.simulation.terrain import Terrain
from gpnav_cli.main import app

SAMPLE_NPZ = Path(__file__).resolve().parents[2] / "data" / "sample" / "npz"
runner = CliRunner()


def tilted(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    return 0.2 * x + 0.1 * np.sin(y)


def posed_map(bias_m: float, sigma_m: float) -> LocalMap:
    pose = np.array([3.0, -1.0, 2.0, 0.1, 0.0, 0.8])
    geometry = GridGeometry.centred(4.0, 2.0, 0.2)
    xs, ys = geometry.cell_centres()
    world = map_to_world_xy(np.stack([xs, ys], axis=-1), pose)
    layers = {name: np.zeros(geometry.shape) for name in LAYERS}
    layers["elevation"] = tilted(world[..., 0], world[..., 1]) - pose[2] + bias_m
    layers["variance"] = np.full(geometry.shape, sigma_m**2)
    return LocalMap(geometry, layers, pose=pose, config={"robot": {"sigma_crit_m": 0.15}})


def test_scores_of_known_errors() -> None:
    terrain = Terrain.from_function(tilted, GridGeometry.centred(20.0, 20.0, 0.1))
    exact = score_frame(posed_map(0.0, 0.01), terrain)
    assert exact["rmse_m"] == pytest.approx(0.0, abs=1e-12) and exact["coverage_2sigma"] == 1.0
    assert exact["cells"] == exact["confident_cells"] == 200
    biased = score_frame(posed_map(0.1, 0.03), terrain)
    assert biased["rmse_m"] == pytest.approx(0.1) and biased["coverage_2sigma"] == 0.0
    unsure = score_frame(posed_map(0.1, 0.2), terrain)  # sigma above sigma_crit: no confident cell
    assert np.isnan(unsure["rmse_m"]) and unsure["rmse_all_m"] == pytest.approx(0.1)
    assert unsure["coverage_2sigma"] == 1.0 and unsure["confident_cells"] == 0


@pytest.fixture(scope="module")
def dem(tmp_path_factory) -> Path:
    t = sample_terrain()
    path = tmp_path_factory.mktemp("truth") / "sample_dem.npz"
    np.savez(
        path, heights=t.heights, cell_size=t.geometry.resolution_m, origin=t.geometry.origin_xy
    )
    return path


def test_map_with_terrain_scores_each_frame_into_summary_and_report(dem, tmp_path) -> None:
    out = tmp_path / "map"
    args = ["map", str(SAMPLE_NPZ), "--out", str(out), "--frames", "0:2", "--no-figures"]
    res = runner.invoke(app, [*args, "--terrain", str(dem)])
    assert res.exit_code == 0, res.output
    assert "2 frames scored" in res.output
    truth = json.loads((out / "summary.json").read_text())["truth"]
    assert set(truth["frames"]) == {"0", "1"} and truth["terrain"] == str(dem)
    for s in truth["frames"].values():
        assert 0.0 < s["rmse_m"] < 0.05 and 0.5 <= s["coverage_2sigma"] <= 1.0
        assert s["confident_cells"] > 1000
    assert truth["median_rmse_m"] == pytest.approx(
        np.median([s["rmse_m"] for s in truth["frames"].values()])
    )
    rep = tmp_path / "report"
    res = runner.invoke(app, ["report", str(out), "--out", str(rep)])
    assert res.exit_code == 0, res.output
    with open(rep / "tables" / "map_accuracy.csv") as f:
        rows = list(csv.DictReader(f))
    assert [int(r["frame"]) for r in rows] == [0, 1]
    assert float(rows[0]["rmse_m"]) == pytest.approx(truth["frames"]["0"]["rmse_m"])
    assert "Map accuracy against the true surface" in (rep / "report.md").read_text()


def test_terrain_without_poses_exits_2_with_one_line(dem, tmp_path) -> None:
    with np.load(SAMPLE_NPZ / sorted(p.name for p in SAMPLE_NPZ.glob("*.npz"))[0]) as npz:
        points = npz["points"]
    write_npz_scan(tmp_path / "scans" / "scan.npz", Scan(points=points, stamp_ns=5))
    res = runner.invoke(
        app,
        ["map", str(tmp_path / "scans"), "--out", str(tmp_path / "m"), "--no-figures",
         "--terrain", str(dem)],
    )  # fmt: skip
    assert res.exit_code == 2
    lines = [ln for ln in res.output.splitlines() if ln.startswith("gpnav: error")]
    assert len(lines) == 1 and "no mapped frame has a pose" in lines[0]
    assert (tmp_path / "m" / "frames" / "frame_000000.npz").is_file()  # the maps are kept
    bad = runner.invoke(app, ["map", str(tmp_path / "scans"), "--terrain", str(tmp_path / "x.npz")])
    assert bad.exit_code == 2 and "x.npz: no such file" in bad.output
