"""The scan memory fills the sensor's blind disc from earlier scans, and resumes exactly."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from gpnav.config import GpnavConfig, merge
from gpnav.grid import GridGeometry
from gpnav.mapping.local_map import LocalMap
from gpnav.mapping.memory import PointMemory
from gpnav.mapping.pipeline import grid_geometry, map_scan
from gpnav.runs.folder import RunFolder
from gpnav.runs.map_run import map_input
from gpnav.simulation.sample import sample_terrain
from gpnav.simulation.terrain import Terrain

# no standing start: the memory alone must fill the blind disc here
CFG = merge(GpnavConfig(), {"sgp": {"iterations": 15, "standing_start": False}})


def test_merge_moves_remembered_points_into_the_current_frame() -> None:
    g = GridGeometry.centred(10.0, 10.0, 0.2)
    memory = PointMemory(2)
    first = np.array([[3.0, 0.0, -0.6], [0.5, 0.5, -0.6]])
    assert memory.merge(first, np.array([0.0, 0, 0, 0, 0, 0]), g) is first
    # the sensor moved 3 m along x and turned 90 deg left; it sees a point 4 m ahead (world y)
    current = np.array([[4.0, 0.0, -0.5]])
    merged = memory.merge(current, np.array([3.0, 0, 0.1, 0, 0, np.pi / 2]), g)
    # world (3, 0) is now at the sensor, world (0.5, 0.5) is 2.5 m behind and 0.5 m right of it
    expected = np.array([[4.0, 0.0, -0.5], [0.0, 0.0, -0.7], [0.5, 2.5, -0.7]])
    np.testing.assert_allclose(
        merged[np.lexsort(merged.T[::-1])], expected[np.lexsort(expected.T[::-1])], atol=1e-12
    )
    # a cell the current scan covers keeps only the current points
    again = memory.merge(np.array([[0.0, 0.0, -0.4]]), np.array([3.0, 0, 0.1, 0, 0, np.pi / 2]), g)
    assert not np.any(np.all(np.isclose(again, [0.0, 0.0, -0.7]), axis=1))


def test_memory_fills_the_blind_disc_around_the_robot(make_scan) -> None:
    flat = Terrain.from_function(
        lambda x, y: 0.3 * np.sin(0.8 * x) * np.cos(0.6 * y), GridGeometry.centred(40, 40, 0.05)
    )
    g = grid_geometry(CFG)
    xs, ys = g.cell_centres()
    disc = np.hypot(xs, ys) < 1.0  # the lowest beam reaches the ground only beyond about 2.2 m
    memory = PointMemory(3)
    for k, x in enumerate((-5.0, -2.5)):
        map_scan(make_scan(flat, x, 0.0, index=k), CFG, memory=memory)
    alone = map_scan(make_scan(flat, 0.0, 0.0, index=2), CFG)
    filled = map_scan(make_scan(flat, 0.0, 0.0, index=2), CFG, memory=memory)

    # the noise floor (sgp.min_noise_m2: the simulated LiDAR has no range noise) is in both maps'
    # variance; what the memory removes is the GP's own uncertainty about the ground in the disc
    def latent_sigma(local_map: LocalMap) -> np.ndarray:
        noise = local_map.hyperparameters["noise_m2"]
        return np.sqrt(np.maximum(local_map["variance"][disc] - noise, 0.0))

    assert np.median(latent_sigma(filled)) < 0.5 * np.median(latent_sigma(alone))
    truth = flat.height(xs, ys) - (flat.height(0.0, 0.0) + 0.6)
    error = np.abs(filled["elevation"] - truth)[disc]
    assert np.sqrt(np.mean(error**2)) < 0.03


def _save_scans(folder: Path, scans: list) -> None:
    """One NPZ scan file a scan, with its stamp and pose, as ``gpnav map`` reads a folder."""
    for scan in scans:
        np.savez(
            folder / f"scan_{scan.index}.npz",
            points=scan.points,
            stamp_ns=np.int64(scan.stamp_ns),
            roll=scan.roll,
            pitch=scan.pitch,
            yaw=scan.yaw,
            position=scan.position,
        )


def test_a_resumed_sequence_equals_an_uninterrupted_one(tmp_path: Path, make_scan) -> None:
    folder = tmp_path / "scans"
    folder.mkdir()
    terrain = sample_terrain()
    _save_scans(folder, [make_scan(terrain, 1.5 * i, 0.3 * i, yaw=0.1, index=i) for i in range(4)])
    whole, part = tmp_path / "whole", tmp_path / "part"
    map_input(folder, whole, CFG, figures=False)
    map_input(folder, part, CFG, frames=slice(0, 2), figures=False)
    resumed = map_input(folder, part, CFG, figures=False)
    assert resumed.skipped == [0, 1] and resumed.written == [2, 3]
    for index in (2, 3):
        a = LocalMap.load(RunFolder(whole).frames.path(index))
        b = LocalMap.load(RunFolder(part).frames.path(index))
        np.testing.assert_allclose(a["elevation"], b["elevation"], atol=1e-4)


def _pit_terrain() -> Terrain:
    """Gentle ground with one pit 3 m deep and 2 m across, 3.5 m ahead of the origin."""
    g = GridGeometry.centred(30, 30, 0.05)
    xs, ys = g.cell_centres()
    z = 0.05 * np.sin(0.7 * xs) * np.cos(0.5 * ys)
    return Terrain(np.where(np.hypot(xs - 3.5, ys) <= 1.0, z - 3.0, z), g, "one-pit")


def test_remembered_drops_stay_the_size_they_were_seen(make_scan) -> None:
    """A remembered drop is widened by the robot's reach once, not once a frame."""
    terrain = _pit_terrain()
    memory = PointMemory(3)
    counts = []
    for k in range(6):  # the robot stands still: every frame sees the same pit
        local_map = map_scan(make_scan(terrain, 0.0, 0.0, index=k), CFG, memory=memory)
        counts.append(int((local_map["negative_obstacle"] > 0).sum()))
        assert local_map["drop"][local_map["negative_obstacle"] == 0].max(initial=0.0) == 0.0
    assert counts[0] > 0
    assert counts[-1] == counts[1]  # the second frame adds what the first remembered, no more


def test_a_resumed_sequence_remembers_the_drops_it_replays(tmp_path: Path, make_scan) -> None:
    folder = tmp_path / "scans"
    folder.mkdir()
    terrain = _pit_terrain()
    # driving towards the pit: its cells fall into the blind disc
    _save_scans(folder, [make_scan(terrain, 0.6 * i, 0.0, index=i) for i in range(4)])
    whole, part = tmp_path / "whole", tmp_path / "part"
    map_input(folder, whole, CFG, figures=False)
    map_input(folder, part, CFG, frames=slice(0, 3), figures=False)
    map_input(folder, part, CFG, figures=False)
    a = LocalMap.load(RunFolder(whole).frames.path(3))
    b = LocalMap.load(RunFolder(part).frames.path(3))
    assert a["negative_obstacle"].sum() > 0
    np.testing.assert_array_equal(a["negative_obstacle"], b["negative_obstacle"])
    np.testing.assert_array_equal(a["drop"], b["drop"])
