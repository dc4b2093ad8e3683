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

and the whole window lies on the terrain. The path is an 8-connected Dijkstra search over safe
cells (edge cost: the 3D length of the step), then shortened by line-of-sight shortcutting: from
each kept vertex, jump to the farthest later vertex whose straight segment stays on safe cells
(sampled every quarter cell), so the length is not inflated by 8-connectivity. ``length_m`` is
the 3D length of that polyline along the true surface (sampled every 5 cm).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from gpnav.config import RobotProfile
from gpnav.errors import InputError
from gpnav.grid import GridGeometry
from gpnav.planning.paths import shortcut as shortcut_polyline
from gpnav.simulation.terrain import Terrain
from gpnav.traversability.features import step_height

_NEIGHBOURS = ((0, 1), (1, 0), (1, 1), (1, -1))  # half of the 8-neighbourhood; edges are symmetric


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


def _segment_samples(a: np.ndarray, b: np.ndarray, spacing_m: float) -> np.ndarray:
    """Points every ``spacing_m`` (at least both ends) on each segment a[i] -> b[i]: (N, S, 2)."""
    length = np.linalg.norm(b - a, axis=-1)
    s = max(2, int(np.ceil(length.max() / spacing_m)) + 1)
    t = np.linspace(0.0, 1.0, s)
    return a[:, None, :] + t[None, :, None] * (b - a)[:, None, :]


def _visible(safety: SafetyMap, a: np.ndarray, bs: np.ndarray) -> np.ndarray:
    """Whether each straight segment a -> bs[j] stays on safe cells."""
    pts = _segment_samples(np.broadcast_to(a, bs.shape), bs, safety.geometry.resolution_m / 4)
    return safety.is_safe_xy(pts).all(axis=1)


def shortcut(safety: SafetyMap, path_xy: np.ndarray) -> np.ndarray:
    """Line-of-sight shortcutting: keep a vertex only where no straight safe segment skips it."""
    return shortcut_polyline(path_xy, lambda a, bs: _visible(safety, a, bs))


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
    start = np.asarray(start_xy, float)
    goal = np.asarray(goal_xy, float)
    _check_inside(safety, start, "start", terrain)
    _check_inside(safety, goal, "goal", terrain)
    if not (safety.is_safe_xy(start) and safety.is_safe_xy(goal)):
        return None
    h, w = safety.geometry.shape
    index = np.arange(h * w).reshape(h, w)
    rows, cols, costs = [], [], []
    res = safety.geometry.resolution_m
    for dr, dc in _NEIGHBOURS:
        r0, r1 = max(0, -dr), h - max(0, dr)
        c0, c1 = max(0, -dc), w - max(0, dc)
        a = (slice(r0, r1), slice(c0, c1))
        b = (slice(r0 + dr, r1 + dr), slice(c0 + dc, c1 + dc))
        both = safety.safe[a] & safety.safe[b]
        dz = safety.heights[b] - safety.heights[a]
        cost = np.sqrt((res * np.hypot(dr, dc)) ** 2 + dz**2)
        rows.append(index[a][both])
        cols.append(index[b][both])
        costs.append(cost[both])
    rows_a, cols_a, costs_a = (np.concatenate(v) for v in (rows, cols, costs))
    graph = coo_matrix((costs_a, (rows_a, cols_a)), shape=(h * w, h * w)).tocsr()
    s_rc, g_rc = safety.geometry.world_to_cell(np.stack([start, goal]))
    s_i, g_i = index[tuple(s_rc)], index[tuple(g_rc)]
    dist, pred = dijkstra(graph, directed=False, indices=s_i, return_predecessors=True)
    if not np.isfinite(dist[g_i]):
        return None
    chain = [g_i]
    while chain[-1] != s_i:  # walks the path (K cells), not the grid
        chain.append(pred[chain[-1]])
    cells = np.array(chain[::-1])
    centres = safety.geometry.cell_to_world(np.stack([cells // w, cells % w], axis=-1))
    grid_path = (
        np.vstack([start, centres[1:-1], goal]) if len(cells) > 1 else np.stack([start, goal])
    )
    path = shortcut(safety, grid_path)
    return OraclePath(path, surface_length_m(terrain, path), safety.safe, safety.geometry)


def unsafe_fraction(
    terrain: Terrain,
    start_xy: tuple[float, float],
    goal_xy: tuple[float, float],
    robot: RobotProfile,
    resolution_m: float = 0.2,
) -> float:
    """Fraction of the straight start-goal line (sampled every quarter cell) on unsafe cells."""
    safety = safety_map(terrain, robot, resolution_m)
    a = np.asarray(start_xy, float)[None]
    b = np.asarray(goal_xy, float)[None]
    pts = _segment_samples(a, b, resolution_m / 4)[0]
    return float(1.0 - safety.is_safe_xy(pts).mean())


def straight_line_safe(
    terrain: Terrain,
    start_xy: tuple[float, float],
    goal_xy: tuple[float, float],
    robot: RobotProfile,
    resolution_m: float = 0.2,
) -> bool:
    """Whether the straight start-goal line stays on safe cells all the way."""
    return unsafe_fraction(terrain, start_xy, goal_xy, robot, resolution_m) == 0.0
