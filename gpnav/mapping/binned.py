"""A plain binned elevation grid, as elevation-mapping systems build it: the grid-rrt baseline.

No model: each cell's elevation is the mean (or max) of the levelled, cropped points that fall in
it (the same ``preprocess`` as the GP map, done by the caller), and a cell no point falls in is
unknown. What a robot
would do without the GP's interpolation, so that ``grid-rrt`` measures what the GP buys.

A single VLP-16 scan covers only about a quarter of a 10 m map at 0.2 m (measured on flat ground:
nothing within about 2 m, rings 0.4-0.9 m apart beyond), so, like elevation_mapping (Fankhauser et
al.), ``BinnedElevationMap`` fuses the last ``memory_scans`` scans through the robot's pose
estimate, and at the first scan initialises its footprint and the blind zone within
``init_radius_m`` to the ground plane under the robot (later, the ground it drives on was seen).
That plane is levelled by the robot's roll and pitch and passes at the median height of the scan's
nearest points (the innermost ring), so it needs no sensor height; it is used only where no point
fell. Unknown cells within ``fill_cells`` of an observed cell take its height: that bridges the
gaps between rings (at most ``2 * fill_cells`` cells) and the last ring's distance to the 5 m
crop; every other cell stays unknown.

Layers (the same names as the GP map): ``elevation`` (m, relative to the sensor, NaN unknown),
``variance`` (0 where known, ``UNKNOWN_VARIANCE_M2`` where unknown, so the uncertainty mask of
``traversability`` sets tau = 1 there), ``slope`` (finite differences where neighbours are known),
``flatness``, ``step_height`` and ``traversability`` from
``gpnav.traversability.features.traversability_layers``.
"""

from __future__ import annotations

import time
from collections import deque
from typing import TYPE_CHECKING

import numpy as np
from scipy import ndimage

from gpnav.config import BaselineConfig, GpnavConfig, to_dict
from gpnav.errors import ConfigError
from gpnav.grid import GridGeometry, levelling_rotation, yaw_rotation
from gpnav.mapping.local_map import LocalMap
from gpnav.traversability.features import traversability_layers

if TYPE_CHECKING:
    from gpnav.ingest.scan import Scan

UNKNOWN_VARIANCE_M2 = 1.0  # sigma = 1 m on unknown cells, far above any robot's sigma_crit_m
STATISTICS = ("mean", "max")


def bin_elevation(
    points_xyz: np.ndarray, geometry: GridGeometry, statistic: str = "mean"
) -> tuple[np.ndarray, np.ndarray]:
    """Per-cell ``statistic`` of the z of ``points_xyz`` (N, 3), m, and the point count per cell.

    Returns (elevation H x W, NaN where no point; count H x W int64). Points outside the grid are
    ignored. Vectorised: ``np.bincount`` for the mean, ``np.maximum.at`` for the max.
    """
    if statistic not in STATISTICS:
        raise ConfigError(
            f"unknown binning statistic {statistic!r} (known: {', '.join(STATISTICS)})"
        )
    pts = np.asarray(points_xyz, dtype=np.float64).reshape(-1, 3)
    h, w = geometry.shape
    inside = geometry.contains(pts[:, :2])
    rc = geometry.world_to_cell(pts[inside, :2])
    flat = rc[:, 0] * w + rc[:, 1]
    z = pts[inside, 2]
    count = np.bincount(flat, minlength=h * w)
    if statistic == "mean":
        total = np.bincount(flat, weights=z, minlength=h * w)
        with np.errstate(invalid="ignore", divide="ignore"):
            elevation = total / count
    else:
        elevation = np.full(h * w, -np.inf)
        np.maximum.at(elevation, flat, z)
    elevation = np.where(count > 0, elevation, np.nan)
    return elevation.reshape(h, w), count.reshape(h, w)


def fill_gaps(elevation_m: np.ndarray, max_cells: int) -> np.ndarray:
    """Unknown (NaN) cells within ``max_cells`` (Euclidean, cells) of a known one take the height
    of the nearest known cell; the rest stay NaN. Bridges gaps of up to ``2 * max_cells`` cells."""
    z = np.asarray(elevation_m, dtype=np.float64)
    known = np.isfinite(z)
    if max_cells <= 0 or not known.any() or known.all():
        return z.copy()
    dist, (ri, ci) = ndimage.distance_transform_edt(~known, return_indices=True)
    return np.where(dist <= max_cells, z[ri, ci], np.nan)


def finite_difference_slope(elevation_m: np.ndarray, resolution_m: float) -> np.ndarray:
    """atan(|grad z|), rad, from finite differences where neighbours are known.

    Per axis: central difference where both neighbours are known, one-sided where one is, and no
    contribution where neither is. NaN on unknown cells.
    """
    z = np.asarray(elevation_m, dtype=np.float64)
    known = np.isfinite(z)
    zp = np.pad(z, 1, constant_values=np.nan)
    kp = np.pad(known, 1, constant_values=False)
    grads = []
    for lo, hi in (
        ((slice(1, -1), slice(0, -2)), (slice(1, -1), slice(2, None))),  # x: columns
        ((slice(0, -2), slice(1, -1)), (slice(2, None), slice(1, -1))),  # y: rows
    ):
        k_lo, k_hi = kp[lo], kp[hi]
        z_lo = np.where(k_lo, zp[lo], 0.0)
        z_hi = np.where(k_hi, zp[hi], 0.0)
        centre = np.where(known, z, 0.0)
        g = np.where(
            k_lo & k_hi,
            (z_hi - z_lo) / (2 * resolution_m),
            np.where(k_hi, (z_hi - centre) / resolution_m, (centre - z_lo) / resolution_m),
        )
        grads.append(np.where(k_lo | k_hi, g, 0.0))
    slope = np.arctan(np.hypot(*grads))
    return np.where(known, slope, np.nan)


def grid_layers(elevation_m: np.ndarray, geometry: GridGeometry, cfg: GpnavConfig) -> dict:
    """The map layers of a binned elevation grid (NaN = unknown); see the module docstring."""
    known = np.isfinite(elevation_m)
    return traversability_layers(
        elevation_m,
        finite_difference_slope(elevation_m, geometry.resolution_m),
        np.where(known, 0.0, UNKNOWN_VARIANCE_M2),
        geometry.resolution_m,
        cfg.robot,
    )


def ground_plane_points(
    roll_rad: float, pitch_rad: float, xy_m: np.ndarray, ground_z_m: float
) -> np.ndarray:
    """Points (N, 3) of the ground plane under the robot at levelled-frame ``xy_m`` (N, 2).

    The plane is parallel to the robot's base (its normal is the body z axis levelled by roll and
    pitch) and passes through (0, 0, ``ground_z_m``): what the robot knows of the ground under it.
    """
    normal = levelling_rotation(roll_rad, pitch_rad)[:, 2]
    xy = np.asarray(xy_m, dtype=np.float64).reshape(-1, 2)
    z = ground_z_m - (normal[0] * xy[:, 0] + normal[1] * xy[:, 1]) / normal[2]
    return np.column_stack([xy, z])


def ground_height_m(points_xyz: np.ndarray, fallback_m: float, share: float = 0.1) -> float:
    """Height of the ground under the sensor (levelled frame): the median z of the ``share`` of
    points nearest to it horizontally (the innermost ring); ``fallback_m`` without points."""
    pts = np.asarray(points_xyz, dtype=np.float64).reshape(-1, 3)
    if len(pts) == 0:
        return float(fallback_m)
    dist = np.hypot(pts[:, 0], pts[:, 1])
    k = max(int(len(pts) * share), 1)
    return float(np.median(pts[np.argpartition(dist, k - 1)[:k], 2]))


class BinnedElevationMap:
    """A robot-centric binned elevation grid fused over scans (see the module docstring).

    Points are kept in the fixed frame through each scan's pose estimate (levelled points turned
    by yaw and moved by the position), and binned on the local grid of the current scan. A scan
    without a pose is mapped on its own.
    """

    def __init__(self, cfg: GpnavConfig) -> None:
        b: BaselineConfig = cfg.baselines  # b.statistic is checked when the config loads
        self.cfg = cfg
        self.points: deque[np.ndarray] = deque(maxlen=max(int(b.memory_scans), 1))
        self.prior: np.ndarray | None = None  # fixed frame: the first scan's ground plane

    def _initial_ground(self, scan: Scan, points: np.ndarray, geometry: GridGeometry) -> np.ndarray:
        """Ground-plane points (levelled frame) of the robot's footprint and its blind zone."""
        robot = self.cfg.robot
        r = geometry.resolution_m
        xs = np.arange(-robot.length_m / 2, robot.length_m / 2 + 1e-9, r / 2)
        ys = np.arange(-robot.width_m / 2, robot.width_m / 2 + 1e-9, r / 2)
        xy = np.stack(np.meshgrid(xs, ys), axis=-1).reshape(-1, 2)
        radius = float(self.cfg.baselines.init_radius_m)
        if radius > 0:
            cx, cy = geometry.cell_centres()
            disc = np.hypot(cx, cy) <= radius
            xy = np.vstack([xy, np.column_stack([cx[disc], cy[disc]])])
        roll = float(scan.roll or 0.0)
        pitch = float(scan.pitch or 0.0)
        ground = ground_height_m(points, -robot.sensor_height_m)
        return ground_plane_points(roll, pitch, xy, ground)

    def update(self, scan: Scan, points: np.ndarray, geometry: GridGeometry) -> LocalMap:
        """Add ``scan``, given as its levelled, cropped ``points`` (n, 3) (``preprocess``, same
        configuration), and return the local map on ``geometry`` centred on its sensor. Stage
        times in ``timings_s``: the caller adds its preprocessing."""
        pose = scan.pose
        t1 = time.perf_counter()
        if pose is None:  # no pose: this scan alone, in its own frame
            local_pts, local_prior = points, self._initial_ground(scan, points, geometry)
        else:
            to_world = yaw_rotation(float(pose[5]))
            if self.prior is None:
                ground = self._initial_ground(scan, points, geometry)
                self.prior = ground @ to_world.T + pose[:3]
            self.points.append(points @ to_world.T + pose[:3])
            local_pts = (np.concatenate(self.points) - pose[:3]) @ to_world
            local_prior = (self.prior - pose[:3]) @ to_world
        statistic = self.cfg.baselines.statistic
        observed, _ = bin_elevation(local_pts, geometry, statistic)
        prior_z, _ = bin_elevation(local_prior, geometry, "mean")
        elevation = np.where(np.isfinite(observed), observed, prior_z)
        elevation = fill_gaps(elevation, int(self.cfg.baselines.fill_cells))
        t2 = time.perf_counter()
        layers = grid_layers(elevation, geometry, self.cfg)
        t3 = time.perf_counter()
        return LocalMap.of_scan(
            scan,
            geometry,
            layers,
            pose=pose,
            hyperparameters={"method": "binned", "statistic": statistic},
            config=to_dict(self.cfg),
            timings_s={"fit": t2 - t1, "traversability": t3 - t2},  # fit: binning and fusion
        )
