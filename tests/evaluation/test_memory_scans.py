"""Scans between maps fill the point memory, so a map's blind disc holds no unseen ground that
the robot only saw between sparse rings from where its last map was made."""

from __future__ import annotations

import numpy as np

from gpnav.config import GpnavConfig
from gpnav.evaluation.methods import GpRrtMethod
from gpnav.grid import GridGeometry
from gpnav.ingest.scan import Scan
from gpnav.simulation.lidar import Lidar
from gpnav.simulation.terrain import Terrain


def _terrain() -> Terrain:
    """Level ground that falls away at 0.15 rad beyond x = 2.5 m: there the far rings of a scan
    from the level part land about 1 m apart."""
    geometry = GridGeometry((301, 301), (-15.0, -15.0), 0.1)
    return Terrain.from_function(
        lambda x, y: -0.15 * np.maximum(np.asarray(x, float) - 2.5, 0.0), geometry, "crest"
    )


def _scan(terrain: Terrain, lidar: Lidar, x: float, index: int) -> Scan:
    cfg = GpnavConfig()
    ground = float(terrain.height(np.array(x), np.array(0.0)))  # the robot stays on level ground
    sensor = np.array([x, 0.0, ground + cfg.robot.sensor_height_m])
    points, _ = lidar.cast(terrain, sensor, np.eye(3), np.random.default_rng(index))
    return Scan(
        points=points,
        stamp_ns=index * 10**8,
        roll=0.0,
        pitch=0.0,
        yaw=0.0,
        position=sensor,
        index=index,
    )


def _unseen_cells(step_m: float) -> int:
    """Unseen cells in the map made 2 m on from the first, with scans every ``step_m`` between."""
    cfg = GpnavConfig()
    terrain, lidar = _terrain(), Lidar(cfg.lidar)
    method = GpRrtMethod(cfg)
    method.step(_scan(terrain, lidar, 0.0, 0), (20.0, 0.0), 0)
    if step_m:
        for i, x in enumerate(np.arange(step_m, 2.0 - 1e-9, step_m), start=1):
            method.remember(_scan(terrain, lidar, float(x), i))
    step = method.step(_scan(terrain, lidar, 2.0, 10), (18.0, 0.0), 1)
    return int(step.local_map["unseen"].sum())


def test_scans_between_maps_leave_no_unseen_ground_ahead() -> None:
    assert _unseen_cells(0.0) > 20  # seen from 2 m back only, between sparse rings
    assert _unseen_cells(0.5) == 0
