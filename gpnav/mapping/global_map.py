"""A global elevation map and plane-fitting traversability: the map of putn-like.

A re-implementation of the idea of PUTN (Jian et al. 2022, "PUTN: A Plane-fitting based Uneven
Terrain Navigation Framework"), not PUTN itself: every scan of a trial, moved into the fixed frame
with the localisation's pose, is binned into one grid over the terrain's whole extent; a plane is
fitted to the observed cells of the window around each cell; and a path to the final goal is
searched over that map and replanned as it grows (gpnav.planning.global_plan).

Traversability of a cell, from the least-squares plane z = a x + b y + c over the observed cells
of its ``plane_window_cells`` window (needs ``min_plane_cells`` of them, else the cell is unknown):

- inclination = atan(|(a, b)|) (PUTN's "slope"; the ``flatness`` layer, the paper's M_f),
- roughness = RMS residual of the observed cells to the plane, m (PUTN's "flatness"),
- sparsity = share of unobserved cells in the window,

    tau = clip(w_i inclination / slope_crit + w_r roughness / roughness_crit
               + w_s sparsity / sparsity_crit, 0, 1),

and tau = 1 where inclination > slope_crit or roughness > roughness_crit (PUTN's hard limits).

The limits are gp-rrt's: the robot's critical slope (``robot.slope_crit_rad``) for the plane's
inclination, and (in ``gpnav.planning.global_plan``) the planner's ``tau_crit`` and footprint.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from gpnav.config import BaselineConfig, CellStatistic, RobotProfile
from gpnav.errors import ConfigError
from gpnav.grid import GridGeometry


class GlobalElevationMap:
    """Running per-cell statistics (count, sum, max of z) of fixed-frame points on ``geometry``."""

    def __init__(self, geometry: GridGeometry, statistic: CellStatistic = "mean") -> None:
        self.geometry = geometry
        self.statistic = statistic
        n = geometry.shape[0] * geometry.shape[1]
        self.count = np.zeros(n, dtype=np.int64)
        self.total = np.zeros(n)
        self.high = np.full(n, -np.inf)

    def add_points(self, world_xyz: np.ndarray) -> int:
        """Bin points (N, 3) in the fixed frame, m; returns how many fell inside the map."""
        pts = np.asarray(world_xyz, dtype=np.float64).reshape(-1, 3)
        inside = self.geometry.contains(pts[:, :2])
        rc = self.geometry.world_to_cell(pts[inside, :2])
        flat = rc[:, 0] * self.geometry.width + rc[:, 1]
        n = self.count.size
        self.count += np.bincount(flat, minlength=n)
        self.total += np.bincount(flat, weights=pts[inside, 2], minlength=n)
        np.maximum.at(self.high, flat, pts[inside, 2])
        return int(inside.sum())

    @property
    def observed(self) -> np.ndarray:
        """H x W: cells at least one point fell in."""
        return (self.count > 0).reshape(self.geometry.shape)

    @property
    def elevation(self) -> np.ndarray:
        """H x W elevation (m, fixed frame), NaN where unobserved."""
        with np.errstate(invalid="ignore", divide="ignore"):
            z = self.total / self.count if self.statistic == "mean" else self.high.copy()
        return np.where(self.count > 0, z, np.nan).reshape(self.geometry.shape)


@dataclass
class PlaneFit:
    """Per-cell plane-fit terms on a grid (H x W each); see the module docstring."""

    inclination_rad: np.ndarray
    roughness_m: np.ndarray
    sparsity: np.ndarray
    assessed: np.ndarray  # bool: enough observed cells for a plane
    traversability: np.ndarray  # NaN where not assessed


def plane_fit_traversability(
    elevation_m: np.ndarray,
    resolution_m: float,
    robot: RobotProfile,
    cfg: BaselineConfig,
) -> PlaneFit:
    """Fit the window plane of every cell at once from box-filtered moments of observed cells."""
    k = int(cfg.plane_window_cells)
    if k < 3 or k % 2 == 0:
        raise ConfigError(f"baselines.plane_window_cells must be odd and >= 3, got {k}")
    z = np.asarray(elevation_m, dtype=np.float64)
    obs = np.isfinite(z)
    wgt = obs.astype(np.float64)
    zo = np.where(obs, z, 0.0)
    h, w = z.shape
    rows, cols = np.mgrid[0:h, 0:w].astype(np.float64)
    rows -= (h - 1) / 2
    cols -= (w - 1) / 2

    def box(a: np.ndarray) -> np.ndarray:
        return ndimage.uniform_filter(a, size=k, mode="constant", cval=0.0) * (k * k)

    n = box(wgt)
    window = box(np.ones_like(z))
    safe_n = np.maximum(n, 1.0)
    ex, ey, ez = box(wgt * cols) / safe_n, box(wgt * rows) / safe_n, box(zo) / safe_n
    cxx = box(wgt * cols * cols) / safe_n - ex * ex
    cyy = box(wgt * rows * rows) / safe_n - ey * ey
    cxy = box(wgt * cols * rows) / safe_n - ex * ey
    cxz = box(cols * zo) / safe_n - ex * ez
    cyz = box(rows * zo) / safe_n - ey * ez
    czz = box(zo * zo) / safe_n - ez * ez
    det = cxx * cyy - cxy * cxy
    assessed = (n >= max(int(cfg.min_plane_cells), 3)) & (det > 1e-9)
    safe_det = np.where(assessed, det, 1.0)
    a = np.where(assessed, (cyy * cxz - cxy * cyz) / safe_det, 0.0)
    b = np.where(assessed, (cxx * cyz - cxy * cxz) / safe_det, 0.0)
    inclination = np.arctan(np.hypot(a, b) / resolution_m)
    roughness = np.sqrt(np.maximum(czz - a * cxz - b * cyz, 0.0))
    sparsity = 1.0 - np.rint(n) / np.rint(window)
    tau = (
        cfg.weight_inclination * inclination / robot.slope_crit_rad
        + cfg.weight_roughness * roughness / cfg.roughness_crit_m
        + cfg.weight_sparsity * sparsity / cfg.sparsity_crit
    )
    tau = np.clip(tau, 0.0, 1.0)
    tau = np.where(
        (inclination > robot.slope_crit_rad) | (roughness > cfg.roughness_crit_m), 1.0, tau
    )
    nan = np.nan
    return PlaneFit(
        inclination_rad=np.where(assessed, inclination, nan),
        roughness_m=np.where(assessed, roughness, nan),
        sparsity=sparsity,
        assessed=assessed,
        traversability=np.where(assessed, tau, nan),
    )
