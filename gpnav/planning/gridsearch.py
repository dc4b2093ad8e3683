"""Shortest paths over grid cells (Dijkstra, 8-connected) and line of sight over a cell mask.

The one grid search of gpnav: the oracle's shortest safe path, the putn-like global plan and the
planner benchmark's reference all call ``shortest_grid_path``, with their own edge cost.

A move joins two free cells; a diagonal move also needs both cells it cuts past to be free, so a
path never passes between two blocked cells (nor clips the corner of one). The cost of a move is
``edge_cost(a, b, step_m)`` of the flat indices of its two cells and its length between the cell
centres (resolution or resolution * sqrt 2); by default the length itself. Costs must be
symmetric and positive; an infinite or NaN cost refuses the move.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from gpnav.grid import GridGeometry
from gpnav.planning.paths import segment_points, shortcut

# (row offset, col offset) of the moves towards higher flat indices; the graph is undirected
_MOVES = ((0, 1), (1, 0), (1, 1), (1, -1))

EdgeCost = Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]


def _length(a: np.ndarray, b: np.ndarray, step_m: np.ndarray) -> np.ndarray:
    return step_m


def grid_graph(free_mask: np.ndarray, resolution_m: float, edge_cost: EdgeCost | None = None):
    """The 8-connected moves of ``free_mask`` (H x W bool), one entry per pair of cells, as a scipy
    CSR matrix (upper triangle; search it with ``directed=False``)."""
    from scipy.sparse import coo_matrix

    cost_of = _length if edge_cost is None else edge_cost
    free = np.asarray(free_mask, dtype=bool)
    h, w = free.shape
    index = np.arange(h * w).reshape(h, w)
    rows, cols, weights = [], [], []
    for dr, dc in _MOVES:
        r0, r1 = 0, h - dr
        c0, c1 = max(0, -dc), w - max(0, dc)
        ok = free[r0:r1, c0:c1] & free[r0 + dr : r1 + dr, c0 + dc : c1 + dc]
        if dr and dc:  # the two cells beside a diagonal move
            ok &= free[r0 + dr : r1 + dr, c0:c1] & free[r0:r1, c0 + dc : c1 + dc]
        src = index[r0:r1, c0:c1][ok]
        dst = src + dr * w + dc
        cost = np.asarray(
            cost_of(src, dst, np.full(src.size, resolution_m * math.hypot(dr, dc))), dtype=float
        )
        keep = np.isfinite(cost)
        rows.append(src[keep])
        cols.append(dst[keep])
        weights.append(cost[keep])
    return coo_matrix(
        (np.concatenate(weights), (np.concatenate(rows), np.concatenate(cols))),
        shape=(h * w, h * w),
    ).tocsr()


def shortest_grid_path(
    free_mask: np.ndarray,
    geometry: GridGeometry,
    start_xy: tuple[float, float],
    goal_xy: tuple[float, float],
    edge_cost: EdgeCost | None = None,
    exact_ends: bool = False,
) -> tuple[np.ndarray, float]:
    """Cheapest 8-connected path of free cells from the start's cell to the goal's cell.

    Returns the cell centres (K, 2) in m and the cost (the length in m by default);
    ``(empty (0, 2), inf)`` when the start or goal lies outside the map or on a blocked cell, or
    no path exists. With ``exact_ends`` the first and last vertices are ``start_xy`` and
    ``goal_xy`` themselves (two vertices when both lie in one cell).
    """
    from scipy.sparse.csgraph import dijkstra

    free = np.asarray(free_mask, dtype=bool)
    if free.shape != geometry.shape:
        raise ValueError(f"free mask of shape {free.shape} on a grid of shape {geometry.shape}")
    h, w = free.shape
    ends = np.array([start_xy, goal_xy], dtype=float)
    cells = geometry.world_to_cell(ends)
    inside = geometry.contains(ends)
    if not inside.all() or not free[cells[0, 0], cells[0, 1]] or not free[cells[1, 0], cells[1, 1]]:
        return np.zeros((0, 2)), math.inf
    start = int(cells[0, 0] * w + cells[0, 1])
    goal = int(cells[1, 0] * w + cells[1, 1])
    dist, pred = dijkstra(
        grid_graph(free, geometry.resolution_m, edge_cost),
        directed=False,
        indices=start,
        return_predecessors=True,
    )
    if not np.isfinite(dist[goal]):
        return np.zeros((0, 2)), math.inf
    chain = [goal]
    while chain[-1] != start:  # walks the path (K cells), not the grid
        chain.append(int(pred[chain[-1]]))
    chain.reverse()
    path = geometry.cell_to_world(np.stack(np.divmod(np.asarray(chain), w), axis=1))
    if exact_ends:
        path = np.vstack([ends[:1], path[1:-1], ends[1:]])
    return path, float(dist[goal])


def line_of_sight(
    mask: np.ndarray, geometry: GridGeometry, a: np.ndarray, bs: np.ndarray
) -> np.ndarray:
    """Whether each straight segment a -> bs[j] (m) stays on ``mask`` cells (H x W bool), sampled
    every quarter cell; a sample outside the grid is off the mask. Returns (len(bs),) bool."""
    bs = np.asarray(bs, dtype=float).reshape(-1, 2)
    pts = segment_points(np.broadcast_to(a, bs.shape), bs, geometry.resolution_m / 4)
    inside = geometry.contains(pts)
    rc = np.where(inside[..., None], geometry.world_to_cell(pts), 0)
    return (inside & mask[rc[..., 0], rc[..., 1]]).all(axis=1)


def shortcut_on_mask(mask: np.ndarray, geometry: GridGeometry, path_xy: np.ndarray) -> np.ndarray:
    """Line-of-sight shortcutting of a polyline (K, 2): keep a vertex only where no straight
    segment on ``mask`` cells skips it."""
    return shortcut(path_xy, lambda a, bs: line_of_sight(mask, geometry, a, bs))
