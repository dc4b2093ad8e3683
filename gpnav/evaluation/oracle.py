"""The ground-truth oracle: the shortest safe path on the true terrain, to judge path lengths.

Safety test (on a grid at ``resolution_m``, 0.2 m by default, over the terrain's extent). With the
robot footprint a square window of ``n`` cells, ``n`` the odd number nearest to
``max(length_m, width_m) / resolution_m`` (5 cells = 1 m for the Husky at 0.2 m), a cell is safe
when, over the window centred on it,

- the largest true slope ``atan(|grad z|)`` (the terrain's own gradient, analytic where it has a
  height function) is at most ``robot.slope_crit_rad``, and
- the magnitude of the step height (``gpnav.traversability.features.step_height``, the map's own
  definition: the height in the window relative to the robot standing on the local plane, up or
  down) is at most ``robot.step_crit_m``,

and the whole window lies on the terrain. The path is gpnav's 8-connected grid search
(``gpnav.planning.gridsearch``) over safe cells, edge cost the 3D length of the step; a diagonal
step needs both cells beside it safe, so it never passes between two unsafe cells. It is then
shortened by line-of-sight shortcutting: from each kept vertex, jump to the farthest later vertex
whose straight segment stays on safe cells (sampled every quarter cell), so the length is not
inflated by 8-connectivity. ``length_m`` is the 3D length of that polyline along the true surface
(sampled every 5 cm).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from gpnav.config import RobotProfile
from gpnav.errors import InputError
from gpnav.grid import GridGeometry
from gpnav.planning.gridsearch import shortcut_on_mask, shortest_grid_path
from gpnav.planning.paths import segment_points
from gpnav.simulation.terrain import Terrain
from gpnav.traversability.features import step_height


@dataclass
class SafetyMap:
    """Per-cell safety of the true terrain on ``geometry``: max slope (rad), step height (m)."""

    safe: np.ndarray  # H x W bool
    slope_rad: np.ndarray  # largest true slope over the footprint
    step_m: np.ndarray  # signed step height over the footprint (the map's M_zeta)
    heights: np.ndarray  # true heights at the cell centres, m
    geometry: GridGeometry

    def is_safe_xy(self, xy: np.ndarray) -> np.ndarray:
        """Safety of the cells holding points ``xy`` (..., 2); False outside the grid."""
        rc = self.geometry.world_to_cell(xy)
        inside = self.geometry.contains(xy)
        rc = np.where(inside[..., None], rc, 0)
        return inside & self.safe[rc[..., 0], rc[..., 1]]


@dataclass
class OraclePath:
    """The shortest safe path: vertices ``path_xy`` (K x 2, m) from start to goal."""

    path_xy: np.ndarray
    length_m: float  # 3D length along the true surface
    safe_mask: np.ndarray  # H x W bool, the safety map the path was searched on
    geometry: GridGeometry

    @property
    def planar_length_m(self) -> float:
        return float(np.linalg.norm(np.diff(self.path_xy, axis=0), axis=1).sum())


def footprint_cells(robot: RobotProfile, resolution_m: float) -> int:
    """Side of the square footprint window in cells: the robot's longer side in cells, rounded,
    then raised to the next odd number when even."""
    n = int(round(max(robot.length_m, robot.width_m) / resolution_m))
    return n if n % 2 else n + 1


def safety_map(terrain: Terrain, robot: RobotProfile, resolution_m: float = 0.2) -> SafetyMap:
    """Evaluate the safety test (module docstring) on a grid over the terrain's extent."""
    xmin, xmax, ymin, ymax = terrain.bounds_xy
    shape = (
        int(np.floor((ymax - ymin) / resolution_m)) + 1,
        int(np.floor((xmax - xmin) / resolution_m)) + 1,
    )
    geometry = GridGeometry(shape, (xmin, ymin), resolution_m)
    xs, ys = geometry.cell_centres()
    z = terrain.height(xs, ys)
    slope = terrain.slope_rad(xs, ys)
    n = footprint_cells(robot, resolution_m)
    max_slope = ndimage.maximum_filter(slope, size=n, mode="nearest")
    step = step_height(z, n)
    safe = (max_slope <= robot.slope_crit_rad) & (np.abs(step) <= robot.step_crit_m)
    border = n // 2
    if border:
        safe[:border] = safe[-border:] = False
        safe[:, :border] = safe[:, -border:] = False
    return SafetyMap(safe, max_slope, step, z, geometry)


def surface_length_m(terrain: Terrain, path_xy: np.ndarray, spacing_m: float = 0.05) -> float:
    """3D length (m) of the polyline ``path_xy`` draped on the true surface."""
    seg = np.linalg.norm(np.diff(path_xy, axis=0), axis=1)
    along = np.concatenate([[0.0], np.cumsum(seg)])
    s = np.union1d(np.linspace(0.0, along[-1], int(np.ceil(along[-1] / spacing_m)) + 1), along)
    x = np.interp(s, along, path_xy[:, 0])
    y = np.interp(s, along, path_xy[:, 1])
    z = terrain.height(x, y)
    return float(np.sqrt(np.diff(x) ** 2 + np.diff(y) ** 2 + np.diff(z) ** 2).sum())


def _check_inside(safety: SafetyMap, xy: np.ndarray, what: str, terrain: Terrain) -> None:
    if not safety.geometry.contains(xy):
        raise InputError(f"{what} ({xy[0]:g}, {xy[1]:g}) lies outside terrain {terrain.name!r}")


def oracle_path(
    terrain: Terrain,
    start_xy: tuple[float, float],
    goal_xy: tuple[float, float],
    robot: RobotProfile,
    resolution_m: float = 0.2,
) -> OraclePath | None:
    """The shortest safe path from ``start_xy`` to ``goal_xy`` on the true terrain, or None.

    None means no safe path exists (the start or goal cell is unsafe, or no safe cells connect
    them); a start or goal outside the terrain is an ``InputError``.
    """
    safety = safety_map(terrain, robot, resolution_m)
    _check_inside(safety, np.asarray(start_xy, float), "start", terrain)
    _check_inside(safety, np.asarray(goal_xy, float), "goal", terrain)
    return safe_path(safety, terrain, start_xy, goal_xy)


def safe_path(
    safety: SafetyMap,
    terrain: Terrain,
    start_xy: tuple[float, float],
    goal_xy: tuple[float, float],
) -> OraclePath | None:
    """The shortest path over the safe cells of ``safety`` (module docstring), or None; its
    length along the surface of ``terrain``."""
    heights = safety.heights.ravel()

    def length_3d(a: np.ndarray, b: np.ndarray, step_m: np.ndarray) -> np.ndarray:
        return np.hypot(step_m, heights[b] - heights[a])

    path, _ = shortest_grid_path(
        safety.safe, safety.geometry, start_xy, goal_xy, edge_cost=length_3d, exact_ends=True
    )
    if len(path) == 0:
        return None
    path = shortcut_on_mask(safety.safe, safety.geometry, path)
    return OraclePath(path, surface_length_m(terrain, path), safety.safe, safety.geometry)


def unsafe_fraction(
    safety: SafetyMap, start_xy: tuple[float, float], goal_xy: tuple[float, float]
) -> float:
    """Fraction of the straight start-goal line (sampled every quarter cell) on unsafe cells;
    0 when it stays on safe cells all the way."""
    a = np.asarray(start_xy, float)[None]
    b = np.asarray(goal_xy, float)[None]
    pts = segment_points(a, b, safety.geometry.resolution_m / 4)[0]
    return float(1.0 - safety.is_safe_xy(pts).mean())
