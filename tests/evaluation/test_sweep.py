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
        ("tasks: [T3]\nn: 2\nmethods: [teleport]\n", "unknown method 'teleport'"),
        ("tasks: [T3]\nn: 2\nlocalization: [gt, gps]\n", "must be gt or noisy"),
        ("terrain: absent.npz\nstart: [0, 0]\ngoal: [1, 1]\nn: 1\n", "no such file"),
        ("n: 2\nblocks:\n  - tasks: [T3]\n    colour: red\n", "blocks[0]: unknown key 'colour'"),
        ("n: 2\nblocks:\n  - tasks: [T3]\n  - tasks: [T3, T4]\n", "blocks[0] and blocks[1]"),
        ("tasks: [T3]\nblocks:\n  - tasks: [T3]\n", "unknown key 'tasks'"),
        ("blocks: []\n", "'blocks' must be a non-empty list"),
        (
            "n: 1\nblocks:\n  - terrain: absent.npz\n    start: [0, 0]\n    goal: [1, 1]\n",
            "every block was skipped",
        ),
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


BLOCKS = """\
methods: [oracle]
n: 1
blocks:
  - terrain: gentle.npz
    name: near
    start: [-2, -1]
    goal: [1, 0.5]
    localization: [gt, noisy]
  - terrain: gentle.npz
    name: far
    start: [-3, -2]
    goal: [2, 1]
    n: 2
    seed: 5
    grid:
      trial.timeout_s: [1.0]
  - terrain: absent.npz
    name: elsewhere
    start: [0, 0]
    goal: [1, 1]
"""


def test_blocks_run_their_own_counts_seeds_and_localisations_and_skip_an_absent_terrain(
    sweep_file, tmp_path
):
    torch.set_num_threads(1)
    path = tmp_path / "blocks.yaml"
    path.write_text(BLOCKS)
    out = tmp_path / "blocks"
    args = ["sweep", str(path), "--out", str(out), "--workers", "1"]
    first = CliRunner().invoke(app, args)
    assert first.exit_code == 0, first.output
    lines = first.output.splitlines()
    skipped = [line for line in lines if line.startswith("skipped:")]
    assert len(skipped) == 1 and "blocks[2]: elsewhere: terrain: no such file" in skipped[0]
    assert "4 trials to run in 3 combinations" in first.output
    assert "estimated wall time" in first.output
    rows = _rows(out / "sweep.csv")
    assert [(r["task"], r["localization"], r["trials"]) for r in rows] == [
        ("near", "gt", "1"),
        ("near", "noisy", "1"),
        ("far", "gt", "2"),
    ]
    assert [r["trial.timeout_s"] for r in rows] == ["", "", "1.0"]
    far = RunFolder(out / "far-oracle" / "trial.timeout_s=1.0")
    assert [r["seed"] for r in _rows(far.trials_csv)] == ["5", "6"]
    assert RunFolder(out / "near-oracle-noisy" / "defaults").trials_csv.is_file()
    # A lost trial: the estimate of the rerun takes the other trial's wall time.
    wall = float(_rows(far.trials_csv)[0]["wall_time_s"])
    far.trajectory_path(1).unlink()
    from gpnav.evaluation.sweep import load_sweep
    from gpnav.runs.sweep import COMBINATION_S, estimate

    guess = estimate(load_sweep(path), out, workers=1)
    assert (guess.trials, guess.from_rows) == (1, 1)
    assert guess.wall_s == pytest.approx(COMBINATION_S + wall)
    again = CliRunner().invoke(app, args)
    assert again.exit_code == 0 and "2 already complete), 1 trials run" in again.output
    # The report: the combinations without grid values are Table I's rows, named by block.
    report = CliRunner().invoke(app, ["report", str(out), "--out", str(tmp_path / "report")])
    assert report.exit_code == 0, report.output
    table = _rows(tmp_path / "report" / "tables" / "table_1.csv")
    assert sorted((r["task"], r["localization"]) for r in table) == [
        ("near", "gt"),
        ("near", "noisy"),
    ]


def test_the_shipped_table_1_protocol_is_the_papers_counts():
    from gpnav.evaluation.sweep import load_sweep
    from gpnav.protocols import protocol_names, protocol_path

    assert "table1" in protocol_names()
    sweep = load_sweep(protocol_path("table1"))
    methods = ["gp-rrt", "grid-rrt", "putn-like", "oracle"]
    counts: dict[tuple[str, str], set[int]] = {}
    for c in sweep.combinations():
        assert c.seed == 0 and not c.values
        counts.setdefault((c.task, c.localization), set()).add(c.n)
    assert {k: v for k, v in counts.items() if k[0] != "envA-mesh"} == {
        ("T1", "gt"): {10},
        ("T1", "noisy"): {10},
        ("T2", "noisy"): {10},
        ("T2", "gt"): {10},
        ("T3", "gt"): {30},
        ("T4", "gt"): {30},
    }
    assert all(b.methods == methods for b in sweep.blocks)
    mesh = [b for b in sweep.blocks if b.terrain is not None]
    if mesh:  # ../shared/data/env_a beside the checkout
        assert (mesh[0].start_xy, mesh[0].goal_xy, mesh[0].preset) == ((-8, 8), (0, -4), "A")
    else:
        assert len(sweep.skipped) == 1 and "envA-mesh" in sweep.skipped[0]


def test_a_name_that_is_neither_a_file_nor_a_shipped_protocol_exits_2_naming_them(tmp_path):
    result = CliRunner().invoke(app, ["sweep", str(tmp_path / "tabel1")])
    assert result.exit_code == 2
    (line,) = result.output.strip().splitlines()
    assert "no such sweep file, nor a shipped protocol (table1)" in line
