"""Closed-loop trials (oracle and gp-rrt, one each) on a LAS tile and a GeoTIFF DEM far from the
origin, through the CLI: both reach the goal, and summary.json says what the terrain was read as
and the offset that maps trial coordinates back to the file's."""

from __future__ import annotations

import json

import pytest
from terrain_files import write_examples
from typer.testing import CliRunner

from gpnav_cli.main import app

EXAMPLES = {"LAS": 0, "GeoTIFF": 2}  # the files of docs/terrains.md's example


@pytest.mark.parametrize("kind", EXAMPLES)
def test_oracle_and_gp_rrt_reach_the_goal_on_a_real_file_terrain(tmp_path, kind) -> None:
    terrain = write_examples(tmp_path / "files")[EXAMPLES[kind]]
    config = tmp_path / "fast.yaml"
    config.write_text(
        "lidar: {azimuth_samples: 600}\nsgp: {iterations: 10}\ntrial: {timeout_s: 40}\n"
    )
    out = tmp_path / "run"
    args = ["trial", "--terrain", str(terrain), "--start", "-5,-3", "--goal", "5,3", "--n", "1"]
    args += ["--method", "oracle,gp-rrt", "--workers", "1", "--config", str(config)]
    result = CliRunner().invoke(app, [*args, "--out", str(out)])
    assert result.exit_code == 0, result.output
    printed = " ".join(result.stdout.split())
    assert f"terrain: {kind}" in printed and "(512346, 4321987) m" in printed
    for folder in (out.with_name("run-oracle"), out):
        summary = json.loads((folder / "summary.json").read_text())
        assert summary["success_rate"] == 1.0, (folder, summary["end_reasons"])
        source = summary["terrain_source"]
        assert source["kind"] == kind and source["offset_m"] == [512346.0, 4321987.0]
        assert source["units"]["crs"] == "EPSG:32633"
        assert 11.0 < summary["oracle_length_m"] < 12.5  # the straight line is 11.7 m
