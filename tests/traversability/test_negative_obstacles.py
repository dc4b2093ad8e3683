"""Sight lines over a pit that swallows the beams (real simulated VLP-16 returns)."""

from __future__ import annotations

import numpy as np
import pytest

from gpnav.config import GpnavConfig
from gpnav.grid import GridGeometry
from gpnav.mapping.pipeline import grid_geometry, scan_sight_lines
from gpnav.simulation.lidar import Lidar
from gpnav.simulation.terrain import Terrain


def test_every_sector_over_a_bottomless_pit_is_bounded() -> None:
    """A pit deeper than the LiDAR's range returns nothing; each 0.5-deg sector over it still gets
    the bound of the beams it lost (the 2-deg bins of missing beams span four sectors)."""
    g = GridGeometry.centred(30, 30, 0.05)
    xs, ys = g.cell_centres()
    pit = (xs >= 3.0) & (np.abs(ys) <= 2.0)  # its far wall lies beyond the LiDAR's range
    terrain = Terrain(np.where(pit, -20.0, 0.0), g, "pit")
    scan = Lidar().scan_at(terrain, 0.0, 0.0, 0.6)
    cfg = GpnavConfig()
    bound = scan_sight_lines(scan, cfg)[0]
    cx, cy = grid_geometry(cfg).cell_centres()
    inside = (cx >= 3.5) & (np.hypot(cx, cy) <= 5.0) & (np.abs(cy) <= 1.5)
    assert inside.sum() > 50
    assert np.isfinite(bound[inside]).all()


def _ditch_map(x0_m: float, width_m: float, depth_m: float):
    """The local map of one scan 0.6 m above flat ground with a ditch across x0..x0 + width."""
    from gpnav.mapping.pipeline import map_scan

    g = GridGeometry.centred(30, 30, 0.05)
    xs, ys = g.cell_centres()
    ditch = (xs >= x0_m) & (xs <= x0_m + width_m) & (np.abs(ys) <= 1.5)
    terrain = Terrain(np.where(ditch, -depth_m, 0.0), g, "ditch")
    local_map = map_scan(Lidar().scan_at(terrain, 0.0, 0.0, 0.6), GpnavConfig())
    cx, cy = local_map.geometry.cell_centres()
    inside = (cx >= x0_m) & (cx <= x0_m + width_m) & (np.abs(cy) <= 1.0) & (np.hypot(cx, cy) <= 5)
    return local_map, inside


@pytest.mark.parametrize(
    ("x0_m", "width_m", "depth_m"), [(3.0, 2.0, 5.0), (3.5, 1.5, 3.0), (2.8, 1.2, 2.0)]
)
def test_a_pit_ahead_is_a_drop_from_rim_to_rim(x0_m: float, width_m: float, depth_m: float) -> None:
    """Its far wall is seen a little below the near rim and most of its floor not at all; the
    unseen strip behind the rim (under rays that came down beyond it: a drop's shadow) and the
    margin a hole's gap hides are drops too (measured before: 42 %, 30 % and 13 % of the pit)."""
    local_map, inside = _ditch_map(x0_m, width_m, depth_m)
    assert inside.sum() > 30
    assert np.mean(local_map["drop"][inside] > 0) >= 0.95


def test_flat_ground_has_no_drops() -> None:
    local_map, _ = _ditch_map(3.0, 2.0, 0.0)
    assert not (local_map["drop"] > 0).any()
