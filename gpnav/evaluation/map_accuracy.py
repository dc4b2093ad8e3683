"""How good one frame's map is against the true terrain, next to two plain grids.

The scans are cast by the project's VLP-16 model (``gpnav.simulation.lidar``) from tilted poses.
Cells within ``radius_m`` of the sensor are split into *observed* (holding at least one point of
the scan) and *unobserved*; on each the map's elevation RMSE is compared with

- the binned mean: the mean height of the points in each cell (observed cells only);
- the nearest-cell fill: every unobserved cell takes the binned mean of its nearest observed cell;

and its 2-sigma coverage is the share of cells whose true height lies in mu +- 2 sqrt(variance).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from gpnav.config import GpnavConfig, LidarConfig
from gpnav.evaluation.accuracy import true_elevation
from gpnav.grid import GridGeometry
from gpnav.ingest.scan import Scan
from gpnav.mapping.fusion import cell_statistics
from gpnav.mapping.local_map import LocalMap
from gpnav.simulation.lidar import Lidar
from gpnav.simulation.terrain import Terrain
from gpnav.traversability.features import nearest_fill

if TYPE_CHECKING:  # torch and GPyTorch load only where a fit runs
    from gpnav.mapping.sgp import Hyperparameters


def scan_set(
    terrain: Terrain,
    count: int,
    seed: int,
    sensor_height_m: float,
    spread_m: float = 6.0,
    tilt_rad: float = 0.12,
    lidar: LidarConfig | None = None,
) -> list[Scan]:
    """``count`` scans from random poses within ``spread_m`` of the terrain's centre: random yaw,
    roll and pitch up to ``tilt_rad``, the sensor ``sensor_height_m`` above the ground."""
    rng = np.random.default_rng(seed)
    sensor = Lidar(lidar or LidarConfig(max_range_m=12.0))
    cx = float(np.mean(terrain.bounds_xy[:2]))
    cy = float(np.mean(terrain.bounds_xy[2:]))
    scans = []
    for i in range(count):
        x, y = cx + rng.uniform(-spread_m, spread_m), cy + rng.uniform(-spread_m, spread_m)
        roll, pitch = rng.uniform(-tilt_rad, tilt_rad, 2)
        yaw = rng.uniform(-np.pi, np.pi)
        scans.append(
            sensor.scan_at(terrain, x, y, sensor_height_m, roll, pitch, yaw, index=i, stamp_ns=i)
        )
    return scans


def binned_mean(points: np.ndarray, geometry: GridGeometry) -> tuple[np.ndarray, np.ndarray]:
    """Mean point height per cell (NaN where empty) and the observed mask."""
    count, mean_z, _, _ = cell_statistics(points, geometry)
    observed = count > 0
    return np.where(observed, mean_z, np.nan), observed


@dataclass
class FrameAccuracy:
    """RMSE (m) of the map, the binned mean and the nearest fill; the map's 2-sigma coverage."""

    observed_cells: int
    unobserved_cells: int
    gp_observed_m: float
    binned_observed_m: float
    gp_unobserved_m: float
    nearest_unobserved_m: float
    coverage_observed: float
    coverage_unobserved: float


def frame_accuracy(
    local_map: LocalMap, points: np.ndarray, terrain: Terrain, radius_m: float = 4.5
) -> FrameAccuracy:
    """Accuracy of ``local_map`` built from the levelled scan ``points`` (n, 3)."""
    g = local_map.geometry
    truth = true_elevation(local_map, terrain)
    binned, observed = binned_mean(points, g)
    filled = nearest_fill(binned)  # each cell: the binned mean of its nearest observed cell
    xs, ys = g.cell_centres()
    near = np.hypot(xs, ys) <= radius_m
    obs, unobs = near & observed, near & ~observed
    error = local_map["elevation"] - truth
    inside = np.abs(error) <= 2.0 * local_map.sigma

    def rmse(e: np.ndarray, mask: np.ndarray) -> float:
        return float(np.sqrt(np.mean(e[mask] ** 2))) if mask.any() else float("nan")

    return FrameAccuracy(
        observed_cells=int(obs.sum()),
        unobserved_cells=int(unobs.sum()),
        gp_observed_m=rmse(error, obs),
        binned_observed_m=rmse(binned - truth, obs),
        gp_unobserved_m=rmse(error, unobs),
        nearest_unobserved_m=rmse(filled - truth, unobs),
        coverage_observed=float(inside[obs].mean()) if obs.any() else float("nan"),
        coverage_unobserved=float(inside[unobs].mean()) if unobs.any() else float("nan"),
    )


def drive_scans(task_name: str, count: int, spacing_m: float = 1.4) -> list[Scan]:
    """``count`` scans every ``spacing_m`` (env B's replanning distance by default) along a
    paper task's straight start-goal line, level, the sensor 0.6 m above the ground, on the
    raster a trial's LiDAR scans."""
    from gpnav.simulation.environments import environment, task

    chosen = task(task_name)
    analytic = environment(chosen.env)
    terrain = Terrain(analytic.heights, analytic.geometry, analytic.name)
    start, goal = np.array(chosen.start_xy), np.array(chosen.goal_xy)
    heading = (goal - start) / np.linalg.norm(goal - start)
    yaw = float(np.arctan2(heading[1], heading[0]))
    sensor = Lidar(LidarConfig())
    return [
        sensor.scan_at(terrain, *(start + heading * spacing_m * i), 0.6, 0.0, 0.0, yaw, index=i)
        for i in range(count)
    ]


def fitted_point_sets(scans: list[Scan], cfg: GpnavConfig) -> list[np.ndarray]:
    """The point sets ``map_scan`` fits over a sequence, with the scan memory and the standing
    start, as a trial's plans see them: what a warm fit's convergence is judged on."""
    from gpnav.mapping.memory import PointMemory
    from gpnav.mapping.pipeline import map_scan
    from gpnav.mapping.sgp import SGPElevationMap

    fitted: list[np.ndarray] = []

    class Recording(SGPElevationMap):
        def fit(self, points: np.ndarray) -> Hyperparameters:
            fitted.append(np.array(points))
            return super().fit(points)

    model, memory = Recording(cfg.sgp), PointMemory(cfg.preprocess.memory_scans)
    for scan in scans:
        map_scan(scan, cfg, model, memory)
    return fitted
