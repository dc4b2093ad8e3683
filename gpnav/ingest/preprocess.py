"""Preprocessing of one scan before the GP fit: level, range band, crop, down-sample, outliers.

Steps, each switchable in ``PreprocessConfig``, in this order:

1. Level (``level``): p' = Ry(pitch) Rx(roll) p, so z is along gravity while x keeps the sensor's
   heading (yaw stays in the sensor frame, as the paper does). A scan without attitude is used
   as it is.
2. Range band ``[min_range_m, max_range_m]`` on the horizontal distance sqrt(x'^2 + y'^2) of the
   levelled point (``range_3d`` uses the 3D distance instead). The minimum drops the robot's body.
3. Crop to the local-map box (``crop_to_map``): |x'| <= width_m / 2 + margin_m,
   |y'| <= height_m / 2 + margin_m, centred on the sensor; and the z band [z_min_m, z_max_m].
4. Voxel down-sampling (``voxel_size_m``; 0 disables): the mean of the points in each voxel.
5. Statistical outlier removal (``outlier_neighbours``; 0 disables): drops points whose mean
   distance to their neighbours exceeds the global mean by ``outlier_std_ratio`` deviations.

Steps 4 and 5 use Open3D. The result is sorted lexicographically so that it does not depend on
Open3D's internal hash order. ``level_returns`` is step 1, ``preprocess_returns`` steps 2-5 and
``preprocess`` both: the map step levels a scan once and hands the levelled returns to the
sight lines and the roughness as well.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from gpnav.config import GridConfig, PreprocessConfig
from gpnav.errors import InputError
from gpnav.grid import levelling_rotation
from gpnav.ingest.scan import Scan, finite_rows


def sensor_range(x: np.ndarray, y: np.ndarray, z: np.ndarray, cfg: PreprocessConfig) -> np.ndarray:
    """The distance (m) the range band measures of levelled, sensor-centred points: horizontal,
    or 3D with ``range_3d``."""
    return np.sqrt(x * x + y * y + z * z if cfg.range_3d else x * x + y * y)


@dataclass(frozen=True)
class LevelledReturns:
    """One scan's finite returns, levelled once a frame (step 1): what preprocessing, the sight
    lines and the roughness of the whole scan start from."""

    raw: np.ndarray  # (n, 3) the finite returns, sensor frame, m
    rotation: np.ndarray  # (3, 3) the levelling rotation, the identity when not levelled
    points: np.ndarray  # (n, 3) raw @ rotation.T when levelled, else raw: preprocessing's start
    applied: bool  # levelled: ``level`` and a known attitude
    index: int = 0  # the scan's frame index and source, for errors
    source: str = ""

    @cached_property
    def levelled(self) -> np.ndarray:
        """(n, 3) the returns the sight lines and the roughness see: ``points`` when levelled,
        else the identity's product, as they have always taken it (it turns -0.0 into 0.0)."""
        return self.points if self.applied else self.raw @ self.rotation.T


def level_returns(scan: Scan, cfg: PreprocessConfig) -> LevelledReturns:
    """The finite returns of ``scan`` and the rotation that levels them (step 1)."""
    raw = finite_rows(np.asarray(scan.points, dtype=np.float64))
    if cfg.level and scan.has_attitude:
        rotation = levelling_rotation(float(scan.roll), float(scan.pitch))
        return LevelledReturns(raw, rotation, raw @ rotation.T, True, scan.index, scan.source)
    return LevelledReturns(raw, np.eye(3), raw, False, scan.index, scan.source)


def preprocess(scan: Scan, cfg: PreprocessConfig, grid: GridConfig) -> np.ndarray:
    """Levelled, cropped, down-sampled points (N, 3) float64, sensor-centred, metres.

    Raises InputError naming ``scan.source`` when no finite point is left.
    """
    return preprocess_returns(level_returns(scan, cfg), cfg, grid)


def preprocess_returns(
    returns: LevelledReturns, cfg: PreprocessConfig, grid: GridConfig
) -> np.ndarray:
    """Steps 2-5 of a scan's levelled returns: ``preprocess`` once the scan is levelled."""
    points = returns.points

    dist = sensor_range(points[:, 0], points[:, 1], points[:, 2], cfg)
    keep = (dist >= cfg.min_range_m) & (dist <= cfg.max_range_m)
    if cfg.crop_to_map:
        half_x = grid.width_m / 2 + cfg.margin_m
        half_y = grid.height_m / 2 + cfg.margin_m
        keep &= (np.abs(points[:, 0]) <= half_x) & (np.abs(points[:, 1]) <= half_y)
    keep &= (points[:, 2] >= cfg.z_min_m) & (points[:, 2] <= cfg.z_max_m)
    points = points[keep]

    if len(points) and (cfg.voxel_size_m > 0 or cfg.outlier_neighbours > 0):
        import open3d as o3d

        cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points))
        if cfg.voxel_size_m > 0:
            cloud = cloud.voxel_down_sample(cfg.voxel_size_m)
        if cfg.outlier_neighbours > 0 and len(cloud.points) > cfg.outlier_neighbours:
            cloud, _ = cloud.remove_statistical_outlier(
                nb_neighbors=cfg.outlier_neighbours, std_ratio=cfg.outlier_std_ratio
            )
        points = np.asarray(cloud.points, dtype=np.float64)
        points = points[np.lexsort((points[:, 2], points[:, 1], points[:, 0]))]

    if len(points) == 0:
        raise InputError(
            f"frame {returns.index}: no point left after preprocessing "
            f"(range {cfg.min_range_m}-{cfg.max_range_m} m, z {cfg.z_min_m}-{cfg.z_max_m} m)",
            returns.source or None,
        )
    return points
