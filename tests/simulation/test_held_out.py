"""Held-out terrains: deterministic generators, a mesh that loads, crossings true to their rule."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest
from scipy import ndimage

from gpnav.config import RobotProfile
from gpnav.evaluation.oracle import safe_path, safety_map
from gpnav.simulation import held_out
from gpnav.simulation.loaders import load_terrain

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))

import draw_crossings  # noqa: E402

RASTERS = (held_out.crests_terrain, held_out.corridor_terrain, held_out.pit_field_terrain)


@pytest.mark.parametrize("make", RASTERS)
def test_raster_generators_are_deterministic_per_seed(make) -> None:
    a, b, other = make(1), make(1), make(2)
    assert a.heights.shape == (360, 360) and a.geometry.resolution_m == 0.1
    assert np.array_equal(a.heights, b.heights)
    assert not np.array_equal(a.heights, other.heights)


def test_smooth_mesh_is_deterministic_and_loads_as_its_surface(tmp_path: Path) -> None:
    first = held_out.smooth_mesh(1, tmp_path / "a.ply")
    assert first == tmp_path / "a.ply"
    assert first.read_bytes() == held_out.smooth_mesh(1, tmp_path / "b.ply").read_bytes()
    terrain = load_terrain(first)
    assert terrain.source["kind"] == "ply mesh"
    assert terrain.bounds_xy == pytest.approx((-18.0, 18.0, -18.0, 18.0))
    surface = held_out._smooth_surface(1).heights
    np.testing.assert_allclose(terrain.heights[::2, ::2], surface, atol=1e-3)
    slope = terrain.slope_rad(*terrain.geometry.cell_centres())
    assert slope.max() > RobotProfile().slope_crit_rad  # an impassable hill


def test_crossings_keep_their_rule(tmp_path: Path) -> None:
    assert 12 <= len(held_out.CROSSINGS) <= 16
    robot = RobotProfile()
    for name, (kind, seed, start, goal) in held_out.CROSSINGS.items():
        terrain = held_out.held_out_terrain(kind, seed, tmp_path)
        safety = safety_map(terrain, robot)
        clearance = ndimage.distance_transform_edt(safety.safe) * safety.geometry.resolution_m
        ends = np.array([start, goal])
        rc = safety.geometry.world_to_cell(ends)
        assert (clearance[rc[:, 0], rc[:, 1]] >= 2.5).all(), name
        straight = float(np.linalg.norm(ends[1] - ends[0]))
        assert 15.0 <= straight <= 25.0, name
        path = safe_path(safety, terrain, start, goal)
        assert path is not None and path.planar_length_m >= 1.05 * straight, name
        assert draw_crossings.draw(terrain, held_out.KINDS.index(kind), seed)[:2] == (start, goal)
