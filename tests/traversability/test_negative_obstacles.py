"""Sight lines over a pit that swallows the beams (real simulated VLP-16 returns)."""

from __future__ import annotations

import numpy as np
import pytest

from gpnav.config import GpnavConfig
from gpnav.grid import GridGeometry
from gpnav.ingest.preprocess import level_returns
from gpnav.mapping.pipeline import grid_geometry
from gpnav.mapping.scan_stages import scan_sight_lines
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
    bound = scan_sight_lines(level_returns(scan, cfg.preprocess), grid_geometry(cfg), cfg)[0]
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


def _approach(width_m: float, depth_m: float, pitch_rad: float = 0.0):
    """Maps of a robot driving +x towards a ditch whose near rim lies at x = 5 m: a scan from
    x = 2 m, then one from x = 4 m (the rim 1 m ahead, inside the blind disc), with a memory."""
    from gpnav.mapping.memory import PointMemory
    from gpnav.mapping.pipeline import map_scan
    from gpnav.mapping.sgp import SGPElevationMap

    g = GridGeometry.centred(40, 40, 0.05)
    xs, ys = g.cell_centres()
    ditch = (xs >= 5.0) & (xs <= 5.0 + width_m)
    terrain = Terrain(np.where(ditch, -depth_m, 0.0), g, "ditch")
    cfg = GpnavConfig()
    model, memory = SGPElevationMap(cfg.sgp), PointMemory(cfg.preprocess.memory_scans)
    maps = [
        map_scan(Lidar().scan_at(terrain, x, 0.0, 0.6, pitch=pitch_rad), cfg, model, memory)
        for x in (2.0, 4.0)
    ]
    cx, cy = maps[-1].geometry.cell_centres()
    inside = (cx + 4.0 >= 5.0) & (cx + 4.0 <= 5.0 + width_m) & (np.abs(cy) <= 1.0)
    return maps, inside


@pytest.mark.parametrize(
    ("width_m", "pitch_rad"), [(1.0, -0.08), (1.2, -0.05), (1.2, -0.12), (1.6, -0.08), (1.2, 0.0)]
)
def test_a_ditch_in_the_blind_disc_that_no_scan_saw_is_unseen(width_m, pitch_rad) -> None:
    """1 m ahead of the robot a ditch lies in the blind disc. Pitched nose-up, the scan 2 m back
    met the ground beyond its rim with its lowest beams: it saw nothing of it, so no drop was
    flagged (without unseen ground: 0, 0, 0 and 57 % of the ditch for the first four cases; the
    level case was flagged before too). Its middle is unseen ground, untraversable with its
    margin; the first scan, with no memory, flags no unseen ground."""
    maps, inside = _approach(width_m, 2.0, pitch_rad)
    assert not (maps[0]["unseen"] > 0).any()
    ditch = maps[-1]["negative_obstacle"][inside] > 0
    assert ditch.mean() >= 0.9
    assert (maps[-1]["traversability"][inside] >= 1.0).mean() >= 0.9


def test_flat_ground_seen_by_the_memory_is_not_unseen() -> None:
    """Ahead the memory saw the ground; behind lies the first scan's own blind disc, which no
    scan could have seen (a robot cannot have seen where it started): neither is unseen."""
    maps, _ = _approach(1.2, 0.0)
    assert not (maps[-1]["unseen"] > 0).any()
    assert not (maps[-1]["negative_obstacle"] > 0).any()


def test_a_robot_that_has_not_moved_has_no_unseen_ground_in_its_disc() -> None:
    """Frames of a bag from one place, a ditch 1-2.2 m ahead: every remembered scan was as blind
    there as this one, so that part is not suspect; only the 0.5 m margin of the ditch's stretch
    beyond the disc (a hole there) reaches into it."""
    from gpnav.mapping.memory import PointMemory
    from gpnav.mapping.pipeline import map_scan

    g = GridGeometry.centred(40, 40, 0.05)
    xs, _ = g.cell_centres()
    terrain = Terrain(np.where((xs >= 1.0) & (xs <= 2.2), -2.0, 0.0), g, "ditch")
    cfg = GpnavConfig()
    memory = PointMemory(cfg.preprocess.memory_scans)
    for _ in range(3):
        local_map = map_scan(Lidar().scan_at(terrain, 0.0, 0.0, 0.6), cfg, None, memory)
    cx, cy = local_map.geometry.cell_centres()
    assert not (local_map["unseen"][np.hypot(cx, cy) < 1.9] > 0).any()


def test_the_blind_disc_of_unseen_ground_follows_the_tilt() -> None:
    """Only the contact plane observed: nose-up pitch (negative, ROS) moves the blind disc's
    edge ahead out and behind in."""
    from gpnav.mapping.fusion import contact_points
    from gpnav.traversability.negative_obstacles import unseen_ground

    cfg = GpnavConfig()
    g = grid_geometry(cfg)
    xs, ys = g.cell_centres()
    observed = np.zeros(g.shape, dtype=bool)
    contact = contact_points(0.6, 0.99, 0.67, 0.1)
    rc = g.world_to_cell(contact[:, :2])
    observed[rc[:, 0], rc[:, 1]] = True
    elevation = np.full(g.shape, -0.6)

    def reach(pitch: float, sign: float) -> float:
        unseen = unseen_ground(elevation, observed, g, cfg.lidar, 0.0, pitch, 0.5)
        along = (np.abs(ys) < 0.1) & (np.sign(xs) == sign)
        return float(np.abs(xs[along & unseen]).max())

    level = reach(0.0, 1.0)
    assert 2.0 <= level <= 2.8 and abs(reach(0.0, -1.0) - level) <= 0.2
    assert reach(-0.1, 1.0) > level + 0.8
    assert reach(-0.1, -1.0) < level - 0.3


def _behind_a_ridge(height_m: float) -> tuple[tuple[np.ndarray, ...], np.ndarray, np.ndarray]:
    """Sight lines of one scan 0.6 m above flat ground with a ridge ``height_m`` high across
    x 2.0..2.6 ahead, the true ground of the local map's cells and the cells behind it."""
    g = GridGeometry.centred(30, 30, 0.05)
    xs, ys = g.cell_centres()
    ridge = (xs >= 2.0) & (xs <= 2.6)
    terrain = Terrain(np.where(ridge, height_m, np.where(xs > 2.6, -0.5, 0.0)), g, "ridge")
    cfg = GpnavConfig()
    scan = Lidar().scan_at(terrain, 0.0, 0.0, 0.6)
    lines = scan_sight_lines(level_returns(scan, cfg.preprocess), grid_geometry(cfg), cfg)
    cx, cy = grid_geometry(cfg).cell_centres()
    truth = np.where((cx >= 2.0) & (cx <= 2.6), height_m, np.where(cx > 2.6, -0.5, 0.0)) - 0.6
    behind = (cx >= 3.0) & (np.hypot(cx, cy) <= 4.8) & (np.abs(cy) <= 1.0)
    return lines, truth, behind


def test_beams_that_went_over_a_ridge_bound_the_ground_behind_it() -> None:
    """A ridge 0.3 m above the sensor stops the lower beams; the upward beams above it returned
    nothing and so passed over the ground behind it: it stands below them."""
    (bound, _, ceiling), truth, behind = _behind_a_ridge(0.9)
    assert behind.sum() > 50
    assert np.isfinite(bound[behind]).all()
    assert np.all(bound[behind] >= truth[behind])
    assert np.isnan(ceiling[behind]).all()  # bounded cells have no ceiling


def test_behind_a_wall_that_stops_every_beam_the_ceiling_is_its_top() -> None:
    """A wall 6 m high 2 m ahead stops all 16 beams: nothing bounds the ground behind it, and
    the highest return of each direction (the top of what hides it) is the ceiling there."""
    (bound, _, ceiling), _, behind = _behind_a_ridge(6.0)
    assert np.isnan(bound[behind]).all()
    assert np.isfinite(ceiling[behind]).all()
    top = 2.0 * np.tan(np.deg2rad(15.0)) + 0.1  # the highest beam meets the wall's face here
    assert np.all(np.abs(ceiling[behind] - top) <= 0.25)
