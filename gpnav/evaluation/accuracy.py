"""Accuracy of a local map against a terrain with known heights.

The map lives in the levelled sensor frame (see ``gpnav.mapping.pipeline``): a cell at map
(x, y) with elevation e lies at fixed-frame ``map_to_world_xy((x, y), pose)`` and height
``pose[2] + e``, where ``pose`` = (x, y, z, roll, pitch, yaw) of the sensor.
"""

from __future__ import annotations

import numpy as np

from gpnav.grid import GridGeometry, map_to_world_xy
from gpnav.mapping.local_map import LocalMap
from gpnav.simulation.terrain import Terrain


def observed_cells(points: np.ndarray, geometry: GridGeometry) -> np.ndarray:
    """H x W bool: cells holding at least one of the (levelled, map-frame) points (n, 3)."""
    xy = np.asarray(points, dtype=np.float64)[:, :2]
    inside = geometry.contains(xy)
    rc = geometry.world_to_cell(xy[inside])
    mask = np.zeros(geometry.shape, dtype=bool)
    mask[rc[:, 0], rc[:, 1]] = True
    return mask


def true_elevation(
    local_map: LocalMap, terrain: Terrain, pose: np.ndarray | None = None
) -> np.ndarray:
    """H x W true terrain height under each cell centre, relative to the sensor (m)."""
    pose = local_map.pose if pose is None else np.asarray(pose, dtype=np.float64)
    if pose is None:
        raise ValueError("the map has no pose; pass the sensor pose")
    xs, ys = local_map.geometry.cell_centres()
    world = map_to_world_xy(np.stack([xs, ys], axis=-1), pose)
    return terrain.height(world[..., 0], world[..., 1]) - pose[2]


def elevation_rmse(
    local_map: LocalMap, terrain: Terrain, cells: np.ndarray, pose: np.ndarray | None = None
) -> float:
    """Root-mean-square elevation error (m) over the ``cells`` mask (e.g. ``observed_cells``)."""
    error = np.asarray(local_map["elevation"], float) - true_elevation(local_map, terrain, pose)
    return float(np.sqrt(np.mean(error[cells] ** 2)))


def coverage_2sigma(
    local_map: LocalMap, terrain: Terrain, cells: np.ndarray, pose: np.ndarray | None = None
) -> float:
    """Share of ``cells`` whose true height lies inside mu +- 2 sigma (sigma of the latent f)."""
    error = np.asarray(local_map["elevation"], float) - true_elevation(local_map, terrain, pose)
    return float(np.mean(np.abs(error[cells]) <= 2.0 * local_map.sigma[cells]))
