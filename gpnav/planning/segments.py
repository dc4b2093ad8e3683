"""Segment checks on the planner's footprint tables (paper, Methodology C).

A segment is resampled at no more than the map resolution; each sample is the centre of a
footprint window m_delta (``robot.planner_footprint_cells``), where n_coll counts the cells with
tau > tau_crit (``FootprintGrid.counts``). A segment is traversable when every n_coll is 0.

Samples at most one cell apart can still cut the corner of a third cell when both the row and the
column change between them; the two cells of such a corner are checked too (conservative by at
most one cell), so no cell under the centre line escapes the check. They make a segment
untraversable but never create an edge node, which needs the footprint at a sample itself.

The edge cost is the 3D length along the terrain (sampled as above) times
``1 + traversability_cost * mean tau``: the one cost of the tree (``gpnav.planning.tree``), the
goal connection and the reported path (``gpnav.planning.rrt_star``).
"""

from __future__ import annotations

import math

import numpy as np

from gpnav.config import PlannerConfig, RobotProfile
from gpnav.mapping.local_map import LocalMap
from gpnav.planning.footprint import FootprintGrid


def segment_cells(
    grid: FootprintGrid, a: np.ndarray, b: complex | np.ndarray, t: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Cells of segments a -> b sampled at fractions ``t``, and the worst n_coll of each.

    a (k,) and b (scalar or (k,)) are points in cell units, ``column + 0.5 + i (row + 0.5)`` as
    complex numbers (``_to_cell_units``), so truncating the real and imaginary parts gives the
    cell; they must lie in [0, W] x [0, H]. Returns the flat cell index of every sample
    (k, len(t)) and the largest n_coll over each segment's samples (k,). Two samples at most one
    cell apart in x and in y may still cut the corner of a third cell when both indices change;
    the two cells of that corner count too, so every cell the centre line passes is checked
    (conservative by at most one cell at such corners). The scalar walk of ``Growth._extend``
    applies the same rule sample by sample.
    """
    p = a[:, None] + (b - a)[:, None] * t
    col = p.real.astype(np.int64)
    row = p.imag.astype(np.int64) * grid.stride
    idx = row + col
    cells = np.concatenate((idx, row[:, :-1] + col[:, 1:], row[:, 1:] + col[:, :-1]), axis=1)
    return idx, grid.counts[cells].max(axis=1)


def segment_cost(
    grid: FootprintGrid, idx: np.ndarray, length_xy: np.ndarray, tau_weight: float
) -> np.ndarray:
    """Edge cost of segments sampled at ``idx`` (k, S) of planar length ``length_xy`` (k,), m.

    The 3D length along the terrain (the samples lifted by the elevation map), times
    ``1 + tau_weight * mean tau`` over the samples. The one cost of the tree, the goal connection
    and the reported path.
    """
    z = grid.elevation[idx]
    h = length_xy / (idx.shape[1] - 1)
    dz = z[:, 1:] - z[:, :-1]
    length = np.sqrt((h * h)[:, None] + dz * dz).sum(axis=1)
    if tau_weight:
        length = length * (1.0 + tau_weight * grid.traversability[idx].mean(axis=1))
    return length


def samples_for(length_m: float, resolution_m: float) -> np.ndarray:
    """Fractions 0..1 that resample a segment of ``length_m`` at no more than the resolution."""
    return np.linspace(0.0, 1.0, max(int(math.ceil(length_m / (0.999 * resolution_m))), 1) + 1)


def tree_samples(planner: PlannerConfig, resolution_m: float) -> np.ndarray:
    """The sample fractions of every tree edge: no edge is longer than ``max(step, near radius)``
    (a new node is steered at most ``step_m`` from its nearest node, and choose-parent and rewire
    join neighbours within the near radius), so one resampling serves them all."""
    return samples_for(max(float(planner.step_m), float(planner.near_radius_m)), resolution_m)


def _to_cell_units(grid: FootprintGrid, xy: np.ndarray) -> np.ndarray:
    """Points (k, 2) in m as complex cell units (``segment_cells``), clamped to the map."""
    g = grid.geometry
    inv = 1.0 / g.resolution_m
    u = np.clip((xy[:, 0] - g.origin_xy[0]) * inv + 0.5, 0.0, g.width)
    v = np.clip((xy[:, 1] - g.origin_xy[1]) * inv + 0.5, 0.0, g.height)
    return u + 1j * v


def check_segments(
    grid: FootprintGrid,
    a: np.ndarray,
    b: np.ndarray,
    tau_weight: float,
    t: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Feasibility (every n_coll = 0), cost and sampled cells of segments a[i] -> b[i] (k, 2), m.

    ``t``: the sample fractions; by default enough for the longest segment. End points outside
    the map are clamped to its extent.
    """
    feasible, idx, length = feasible_segments(grid, a, b, t)
    return feasible, segment_cost(grid, idx, length, tau_weight), idx


def feasible_segments(
    grid: FootprintGrid, a: np.ndarray, b: np.ndarray, t: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``check_segments`` without the cost: feasibility, sampled cells and lengths (m)."""
    length = np.hypot(*(b - a).T)
    if t is None:
        t = samples_for(float(length.max(initial=0.0)), grid.geometry.resolution_m)
    idx, worst = segment_cells(grid, _to_cell_units(grid, a), _to_cell_units(grid, b), t)
    return worst == 0, idx, length


def planner_grid(
    local_map: LocalMap,
    planner: PlannerConfig,
    robot: RobotProfile,
    free_xy: tuple[float, float] | None = None,
) -> FootprintGrid:
    """The footprint tables of ``local_map`` that the planner checks (``planner.tau_crit``, the
    robot's ``planner_footprint_cells``); ``free_xy``: where the robot's own footprint is free."""
    return FootprintGrid.build(
        local_map.geometry,
        local_map["traversability"],
        local_map["elevation"],
        planner.tau_crit,
        robot.planner_footprint_cells,
        free_xy=free_xy,
    )


def path_clear(
    local_map: LocalMap,
    path_xy: np.ndarray,
    planner: PlannerConfig,
    robot: RobotProfile,
    start_xy: tuple[float, float] = (0.0, 0.0),
) -> bool:
    """Whether ``plan_path`` could still take the polyline ``path_xy`` (K, 2, map frame, m) on
    ``local_map``: every footprint along it within ``planner.tau_crit`` (the robot's own
    footprint at ``start_xy`` free, as ``plan_path`` has it). The part outside the map is not
    judged. A robot keeps its path while this holds (``gpnav.evaluation.trial``)."""
    path = np.asarray(path_xy, dtype=np.float64).reshape(-1, 2)
    g = local_map.geometry
    inside = g.contains(path)
    if len(path) < 2 or not inside.any():
        return True
    last = int(np.flatnonzero(inside).max())
    path = path[: last + 1]
    grid = planner_grid(
        local_map, planner, robot, tuple(start_xy) if planner.clear_start_footprint else None
    )
    return bool(feasible_segments(grid, path[:-1], path[1:])[0].all())
