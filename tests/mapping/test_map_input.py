"""map_input and `gpnav map` over an NPZ sequence written to a temporary folder."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from gpnav import __version__
from gpnav.config import GpnavConfig, merge
from gpnav.errors import ConfigError
from gpnav.mapping.local_map import LocalMap
from gpnav.runs.folder import RunFolder
from gpnav.runs.map_run import map_input
from gpnav.simulation.sample import sample_terrain
from gpnav_cli.main import app

# No scan memory here: frame 2 (five points) must fail on its own, not borrow from frame 1.
CFG = merge(GpnavConfig(), {"sgp": {"iterations": 15}, "preprocess": {"memory_scans": 0}})


@pytest.fixture
def sequence(tmp_path: Path, make_scan) -> Path:
    """Three NPZ scans of the sample terrain (documented schema), one with too few points."""
    folder = tmp_path / "scans"
    folder.mkdir()
    terrain = sample_terrain()
    for index in range(3):
        scan = make_scan(terrain, 0.3 * index, 0.1 * index, yaw=0.2, roll=0.03, pitch=-0.05)
        points = scan.points if index != 2 else scan.points[:5]
        np.savez(
            folder / f"scan_{index}.npz",
            points=points,
            stamp_ns=np.int64(scan.stamp_ns + index),
            roll=scan.roll,
            pitch=scan.pitch,
            yaw=scan.yaw,
            position=scan.position,
        )
    return folder


def test_sequence_writes_frames_summary_and_resumes(sequence: Path, tmp_path: Path) -> None:
    out = tmp_path / "out"
    calls: list[tuple[int, int]] = []
    result = map_input(
        sequence, out, CFG, figures=False, progress=lambda d, t: calls.append((d, t))
    )
    assert result.written == [0, 1] and list(result.failed) == [2]
    assert "too few" in result.failed[2] or "finite points" in result.failed[2]
    assert calls[-1] == (3, 3)
    for index in (0, 1):
        local_map = LocalMap.load(RunFolder(out).frames.path(index))
        assert local_map.frame_index == index
        assert local_map.hyperparameters["lengthscale_m"] > 0
        assert local_map.pose is not None and local_map.timings_s["total"] > 0
    assert not RunFolder(out).frames.path(0, ".png").exists()
    summary = json.loads((out / "summary.json").read_text())
    assert summary["frame_count"] == 2 and summary["gpnav_version"] == __version__
    assert summary["attitude_source"] == "file"
    assert summary["config"]["sgp"]["iterations"] == 15
    assert set(summary["stage_times_s"]["total"]) == {"median_s", "p95_s", "frames"}

    before = RunFolder(out).frames.path(0).stat().st_mtime_ns
    again = map_input(sequence, out, CFG, figures=False)
    assert again.skipped == [0, 1] and again.written == [] and list(again.failed) == [2]
    assert RunFolder(out).frames.path(0).stat().st_mtime_ns == before
    assert again.timings_s["fit"]["frames"] == 2  # read back from the frames

    with pytest.raises(ConfigError, match="different configuration"):
        map_input(sequence, out, merge(CFG, {"sgp": {"inducing_points": 50}}), figures=False)
    with pytest.raises(ConfigError, match="different configuration"):
        map_input(sequence, out, merge(CFG, {"robot": {"sigma_crit_m": 0.2}}), figures=False)
    # keys that do not shape the map (planner, trial, the robot's planner footprint) resume
    other = {"planner": {"tau_crit": 0.5}, "trial": {"timeout_s": 9.0}}
    other["robot"] = {"planner_footprint_cells": 5}
    resumed = map_input(sequence, out, merge(CFG, other), figures=False)
    assert resumed.skipped == [0, 1] and resumed.written == []

    forced = map_input(sequence, out, CFG, frames=slice(1, 2), figures=True, force=True)
    assert forced.written == [1] and forced.frame_count == 1
    assert RunFolder(out).frames.path(1, ".png").stat().st_size > 10_000


def test_map_command(sequence: Path, tmp_path: Path) -> None:
    runner = CliRunner()
    out = tmp_path / "cli"
    config = tmp_path / "fast.toml"
    config.write_text("[sgp]\niterations = 10\n")
    args = ["map", str(sequence), "--out", str(out), "--frames", "0:2", "--no-figures"]
    result = runner.invoke(app, [*args, "--config", str(config)])
    assert result.exit_code == 0, result.output
    assert "2 frames mapped" in " ".join(result.output.split())
    assert sorted(p.name for p in (out / "frames").iterdir()) == [
        "frame_000000.npz",
        "frame_000001.npz",
    ]
    result = runner.invoke(app, [*args, "--config", str(config)])
    assert result.exit_code == 0
    assert "0 frames mapped, 2 already there" in " ".join(result.output.split())

    bad = runner.invoke(app, ["map", str(tmp_path / "missing.npz"), "--out", str(out)])
    assert bad.exit_code == 2 and "no such file" in bad.output
    assert len(bad.output.strip().splitlines()) == 1
    bad = runner.invoke(app, ["map", str(sequence), "--frames", "a:b"])
    assert bad.exit_code == 2


def test_a_frame_without_finite_points_is_recorded_and_the_run_goes_on(
    tmp_path: Path, make_scan
) -> None:
    from gpnav.ingest.scan import Scan
    from gpnav.ingest.writers import write_bag

    terrain = sample_terrain()
    good = [make_scan(terrain, 0.5 * k, 0.0, index=k) for k in range(3)]
    empty = Scan(np.full((10, 3), np.nan), good[1].stamp_ns, roll=0.0, pitch=0.0, yaw=0.0)
    bag = write_bag(tmp_path / "gap_mcap", [good[0], empty, good[2]], kind="mcap")
    result = map_input(bag, tmp_path / "out", CFG, figures=False)
    assert result.written == [0, 2] and list(result.failed) == [1]
    assert "finite" in result.failed[1]

    np.savez(tmp_path / "nan.npz", points=np.full((5, 3), np.nan))
    cli = CliRunner().invoke(app, ["map", str(tmp_path / "nan.npz"), "--out", str(tmp_path / "o")])
    assert cli.exit_code == 2
    lines = cli.stderr.strip().splitlines()
    assert len(lines) == 1 and "no frame could be mapped" in lines[0] and "nan.npz" in lines[0]
    assert (tmp_path / "o" / "summary.json").is_file()


def test_resume_after_a_kill_finishes_missing_panels_and_removes_temporaries(
    sequence: Path, tmp_path: Path
) -> None:
    out = tmp_path / "out"
    first = map_input(sequence, out, CFG, frames=slice(0, 2), figures=True)
    assert first.written == [0, 1]
    # What a SIGKILL between a frame's map and its panel leaves: the .npz, no .png, and the
    # panel's (and the summary's) temporary files, never renamed.
    RunFolder(out).frames.path(1, ".png").unlink()
    leftovers = [
        out / "frames" / ".frame_000001.png.k1ll3d_0.tmp.png",
        out / "frames" / ".frame_000002.npz.abcd1234.tmp.npz",
        out / ".summary.json.zz9_zz9z.tmp.json",
    ]
    for p in leftovers:
        p.write_bytes(b"")
    keep = out / "frames" / "notes.txt"  # not ours: left alone
    keep.write_text("mine")
    npz_mtime = RunFolder(out).frames.path(1).stat().st_mtime_ns

    again = map_input(sequence, out, CFG, frames=slice(0, 2), figures=True)
    assert again.skipped == [0, 1] and again.written == []
    assert RunFolder(out).frames.path(1, ".png").stat().st_size > 10_000  # drawn from the saved map
    assert (
        RunFolder(out).frames.path(1).stat().st_mtime_ns == npz_mtime
    )  # the map is not recomputed
    assert not any(p.exists() for p in leftovers) and keep.read_text() == "mine"

    # Without --figures a missing panel is not wanted, so the frame is done as it is.
    RunFolder(out).frames.path(0, ".png").unlink()
    assert map_input(sequence, out, CFG, frames=slice(0, 1), figures=False).skipped == [0]
    assert not RunFolder(out).frames.path(0, ".png").exists()
