"""gpnav sweep: a grid of configurations, one trial folder a combination, sweep.csv, resume."""

from __future__ import annotations

import csv

import numpy as np
import pytest
import torch
from typer.testing import CliRunner

from gpnav.grid import GridGeometry
from gpnav.runs.folder import RunFolder
from gpnav.simulation.terrain import Terrain
from gpnav_cli.main import app

SWEEP = """\
terrain: gentle.npz
start: [-2, -1]
goal: [1, 0.5]
n: 1
seed: 3
grid:
  trial.timeout_s: [1.0, 2.0]
  lidar.azimuth_samples: [300]
"""


def _rows(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


@pytest.fixture()
def sweep_file(tmp_path):
    t = Terrain.from_function(
        lambda x, y: 0.1 * np.sin(0.3 * x) * np.cos(0.25 * y) + 0.02 * x,
        GridGeometry.centred(12.0, 10.0, 0.1),
    )
    np.savez(tmp_path / "gentle.npz", heights=t.heights, cell_size=0.1, origin=t.geometry.origin_xy)
    path = tmp_path / "grid.yaml"
    path.write_text(SWEEP)
    return path


def test_a_two_by_one_sweep_writes_two_rows_and_resumes(sweep_file, tmp_path):
    torch.set_num_threads(1)
    out = tmp_path / "sweep"
    args = ["sweep", str(sweep_file), "--out", str(out), "--workers", "1"]
    first = CliRunner().invoke(app, args)
    assert first.exit_code == 0, first.output
    rows = _rows(out / "sweep.csv")
    assert [r["trial.timeout_s"] for r in rows] == ["1.0", "2.0"]
    assert all(r["lidar.azimuth_samples"] == "300" and r["trials"] == "1" for r in rows)
    assert list(rows[0])[:5] == [
        "trial.timeout_s",
        "lidar.azimuth_samples",
        "task",
        "method",
        "localization",
    ]
    folders = sorted(p.parent for p in out.glob("*/*/trials.csv"))
    assert len(folders) == 2
    # An ordinary trial folder: the second combination drove for its 2 s timeout.
    with np.load(RunFolder(folders[1]).trajectory_path(0)) as npz:
        assert npz["t"][-1] == pytest.approx(2.0, abs=0.06)
    again = CliRunner().invoke(app, args)
    assert again.exit_code == 0 and "2 already complete" in again.output
    assert _rows(out / "sweep.csv") == rows
    RunFolder(folders[0]).trajectory_path(
        0
    ).unlink()  # a lost trial is run again, with the same result
    third = CliRunner().invoke(app, args)
    assert third.exit_code == 0 and "1 already complete), 1 trials run" in third.output
    timing = ("wall_time_s",)
    assert [{k: v for k, v in r.items() if k not in timing} for r in _rows(out / "sweep.csv")] == [
        {k: v for k, v in r.items() if k not in timing} for r in rows
    ]
    report = CliRunner().invoke(app, ["report", str(out), "--out", str(tmp_path / "report")])
    assert report.exit_code == 0, report.output
    png = tmp_path / "report" / "figures" / "sweep_sweep.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "Sweep sweep" in (tmp_path / "report" / "report.md").read_text()


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("tasks: [T3]\nn: 2\ncolour: red\n", "unknown key 'colour'"),
        ("tasks: [T3]\nn: 2\ngrid:\n  planner.tau_crit: [0.5, high]\n", "expected a number"),
        ("tasks: [T3]\nn: 2\ngrid:\n  planner.tau: [0.5]\n", "unknown key 'tau'"),
        ("tasks: [T9]\nn: 2\n", "unknown task"),
        ("tasks: [T3]\nn: two\n", "'n' must be a whole number"),
        ("tasks: [T3]\nn: 2\ngrid:\n  planner.tau_crit: 0.5\n", "non-empty list"),
    ],
)
def test_a_bad_sweep_file_exits_2_with_one_line_before_running(tmp_path, text, message):
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    out = tmp_path / "out"
    result = CliRunner().invoke(app, ["sweep", str(path), "--out", str(out)])
    assert result.exit_code == 2
    lines = result.output.strip().splitlines()
    assert len(lines) == 1 and str(path) in lines[0] and message in lines[0], result.output
    assert not out.exists()
