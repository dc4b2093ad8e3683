"""Traversability terms of the paper (Sec. III-B): small pure functions on H x W grids.

Windows are ``k x k`` cells centred on each cell (``k`` odd, the footprint m_delta). At the map
border a window is truncated to the cells inside the map: flatness fits its plane to those cells
only and step height compares only those, so border cells are judged on less terrain rather than
on invented values.

``traversability_layers`` chains them into the named layers of a map, the one chain of every map
gpnav builds (the GP map, the binned grid of grid-rrt, the global map of putn-like).
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from gpnav.config import RobotProfile
from gpnav.errors import ConfigError


def _check_window(window_cells: int) -> None:
    if window_cells < 1 or window_cells % 2 == 0:
        raise ConfigError(f"footprint window must be an odd number of cells, got {window_cells}")


def slope_from_gradient(gradient: np.ndarray) -> np.ndarray:
    """M_Delta = atan(|grad mu|), rad, from the elevation gradient (..., 2)."""
    return np.arctan(np.hypot(gradient[..., 0], gradient[..., 1]))


def flatness(elevation_m: np.ndarray, resolution_m: float, window_cells: int) -> np.ndarray:
    """M_f: inclination (rad) of the least-squares plane z = a x + b y + c over each window.

    Box filters of the moments x, y, z, xx, xy, yy, xz, yz (x, y in cell units, relative to the
    map centre) give each window's covariances; (a, b) solves the 2 x 2 normal equations, and
    the inclination is atan(|(a, b)| / resolution).
    """
    _check_window(window_cells)
    z = np.asarray(elevation_m, dtype=np.float64)
    h, w = z.shape
    rows, cols = np.mgrid[0:h, 0:w].astype(np.float64)
    rows -= (h - 1) / 2
    cols -= (w - 1) / 2

    def box(a: np.ndarray) -> np.ndarray:
        return ndimage.uniform_filter(a, size=window_cells, mode="constant", cval=0.0)

    count = box(np.ones_like(z))
    ex, ey, ez = box(cols) / count, box(rows) / count, box(z) / count
    cxx = box(cols * cols) / count - ex * ex
    cyy = box(rows * rows) / count - ey * ey
    cxy = box(cols * rows) / count - ex * ey
    cxz = box(cols * z) / count - ex * ez
    cyz = box(rows * z) / count - ey * ez
    det = cxx * cyy - cxy * cxy
    ok = det > 1e-12  # a window of one row or column defines no plane
    safe = np.where(ok, det, 1.0)
    a = np.where(ok, (cyy * cxz - cxy * cyz) / safe, 0.0)
    b = np.where(ok, (cxx * cyz - cxy * cxz) / safe, 0.0)
    return np.arctan(np.hypot(a, b) / resolution_m)


def step_height(elevation_m: np.ndarray, window_cells: int) -> np.ndarray:
    """M_zeta: the height (m) in each window relative to the robot's height, signed.

    The paper (after its reference 5354535) takes "the max height within a window relative to
    the current robot height". The robot standing on cell c stands on the local plane through
    z_c with the terrain's gradient at c (central differences, one-sided at the border), so the
    height of window cell i relative to it is z_i - (z_c + grad z_c . (p_i - p_c)). M_zeta is the
    largest of these in magnitude, with its sign: > 0 a step up, < 0 a drop. A plane through the
    robot (level or tilted) has M_zeta = 0 and a 0.3 m step in the window gives 0.3 m, where
    max - min would count a plain slope as a step. Window cells outside the map are left out.
    Shared by the map and the oracle (gpnav.evaluation.oracle); traversability uses |M_zeta|.
    """
    _check_window(window_cells)
    z = np.asarray(elevation_m, dtype=np.float64)
    h, w = z.shape
    grad_row = np.gradient(z, axis=0) if h > 1 else np.zeros_like(z)  # per cell
    grad_col = np.gradient(z, axis=1) if w > 1 else np.zeros_like(z)
    lo = window_cells // 2
    padded = np.pad(z, lo, mode="constant", constant_values=np.nan)
    best = np.zeros_like(z)
    for dr in range(-lo, lo + 1):  # the k x k offsets of the window, each over the whole grid
        for dc in range(-lo, lo + 1):
            shifted = padded[lo + dr : lo + dr + h, lo + dc : lo + dc + w]
            rel = shifted - (z + grad_row * dr + grad_col * dc)
            best = np.where(np.abs(rel) > np.abs(best), rel, best)  # NaN (outside) never wins
    return best


def traversability(
    slope_rad: np.ndarray,
    flatness_rad: np.ndarray,
    step_height_m: np.ndarray,
    sigma_m: np.ndarray,
    robot: RobotProfile,
) -> np.ndarray:
    """M_tau in [0, 1] (1 = untraversable), absolute critical values, then the uncertainty mask.

    tau = clip(w_s slope / s_crit + w_f flatness / f_crit + w_z |step| / zeta_crit, 0, 1), and
    tau = 1 where sigma > sigma_crit (a drop counts like a step up).
    """
    tau = (
        robot.weight_slope * np.asarray(slope_rad) / robot.slope_crit_rad
        + robot.weight_flatness * np.asarray(flatness_rad) / robot.flatness_crit_rad
        + robot.weight_step * np.abs(np.asarray(step_height_m)) / robot.step_crit_m
    )
    tau = np.clip(tau, 0.0, 1.0)
    return np.where(np.asarray(sigma_m) > robot.sigma_crit_m, 1.0, tau)


def nearest_fill(elevation_m: np.ndarray) -> np.ndarray:
    """Every NaN cell takes the nearest known height (0 when none is known): an input for the
    window filters that keeps unknown cells from spreading NaN into their known neighbours."""
    z = np.asarray(elevation_m, dtype=np.float64)
    known = np.isfinite(z)
    if known.all():
        return z.copy()
    if not known.any():
        return np.zeros_like(z)
    _, (ri, ci) = ndimage.distance_transform_edt(~known, return_indices=True)
    return z[ri, ci]


# The robot's fields that the map step reads (``traversability_layers``, the standing start's
# contact plane, the widening of drops by the robot's reach): all of a robot that shapes a map.
MAP_ROBOT_KEYS = (
    "sensor_height_m",
    "length_m",
    "width_m",
    "footprint_cells",
    "slope_crit_rad",
    "flatness_crit_rad",
    "step_crit_m",
    "sigma_crit_m",
    "weight_slope",
    "weight_flatness",
    "weight_step",
)


def traversability_layers(
    elevation_m: np.ndarray,
    slope_rad: np.ndarray,
    variance_m2: np.ndarray,
    resolution_m: float,
    robot: RobotProfile,
    negative_obstacle: np.ndarray | None = None,
) -> dict[str, np.ndarray]:
    """The layers ``elevation``, ``variance``, ``slope``, ``flatness``, ``step_height`` and
    ``traversability`` (H x W each) of a map from its elevation, slope and variance.

    With ``negative_obstacle`` (H x W bool: drops the sensor cannot see into, see
    ``gpnav.traversability.negative_obstacles``) tau is 1 there, and the mask is returned as the
    layer ``negative_obstacle`` (0 / 1).

    Flatness and step height take the robot's ``footprint_cells`` window. Unknown cells (NaN
    elevation) are filled with the nearest known height for the window filters, so they do not
    spread NaN into their known neighbours, and get NaN flatness and step height; their slope
    counts as 0 in tau, where the variance (large there) masks them through sigma_crit.
    """
    known = np.isfinite(elevation_m)
    everywhere = bool(known.all())
    filled = elevation_m if everywhere else nearest_fill(elevation_m)
    flat = flatness(filled, resolution_m, robot.footprint_cells)
    step = step_height(filled, robot.footprint_cells)
    slope_in = slope_rad if everywhere else np.where(known, slope_rad, 0.0)
    tau = traversability(slope_in, flat, step, np.sqrt(variance_m2), robot)
    if not everywhere:
        flat = np.where(known, flat, np.nan)
        step = np.where(known, step, np.nan)
    layers = {
        "elevation": elevation_m,
        "variance": variance_m2,
        "slope": slope_rad,
        "flatness": flat,
        "step_height": step,
        "traversability": tau,
    }
    if negative_obstacle is not None:
        layers["traversability"] = np.where(negative_obstacle, 1.0, tau)
        layers["negative_obstacle"] = np.asarray(negative_obstacle, dtype=np.float64)
    return layers
