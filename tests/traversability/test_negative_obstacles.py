"""Sight lines over a pit that swallows the beams (real simulated VLP-16 returns)."""

from __future__ import annotations

import numpy as np

from gpnav.config import GpnavConfig
from gpnav.grid import GridGeometry
from gpnav.mapping.pipeline import grid_geometry, scan_sight_bound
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
    bound = scan_sight_bound(scan, cfg)
    cx, cy = grid_geometry(cfg).cell_centres()
    inside = (cx >= 3.5) & (np.hypot(cx, cy) <= 5.0) & (np.abs(cy) <= 1.5)
    assert inside.sum() > 50
    assert np.isfinite(bound[inside]).all()
