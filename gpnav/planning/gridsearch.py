"""Shortest path over free grid cells (Dijkstra, 8-connected), the reference for path quality.

A move joins two free cells; a diagonal move also needs both cells it cuts past to be free, so the
path never squeezes between two blocked corners. Edge weights are the metric distances between
cell centres (resolution or resolution * sqrt 2).
"""

from __future__ import annotations

import math

import numpy as np

from gpnav.grid import GridGeometry

# (row offset, col offset) of the moves towards higher flat indices; the graph is undirected
_MOVES = ((0, 1), (1, 0), (1, 1), (1, -1))


def grid_graph(free_mask: np.ndarray, resolution_m: float):
    """The 8-connected graph of ``free_mask`` (H x W bool) as a symmetric scipy CSR matrix."""
    from scipy.sparse import coo_matrix

    free = np.asarray(free_mask, dtype=bool)
    h, w = free.shape
    index = np.arange(h * w).reshape(h, w)
    rows, cols, weights = [], [], []
    for dr, dc in _MOVES:
        r0, r1 = 0, h - dr
        c0, c1 = max(0, -dc), w - max(0, dc)
        a = free[r0:r1, c0:c1]
        b = free[r0 + dr : r1 + dr, c0 + dc : c1 + dc]
        ok = a & b
        if dr and dc:  # the two orthogonal neighbours of a diagonal move
            ok &= free[r0 + dr : r1 + dr, c0:c1] & free[r0:r1, c0 + dc : c1 + dc]
        src = index[r0:r1, c0:c1][ok]
        rows.append(src)
        cols.append(src + dr * w + dc)
        weights.append(np.full(src.size, resolution_m * math.hypot(dr, dc)))
    r = np.concatenate(rows)
    c = np.concatenate(cols)
    wgt = np.concatenate(weights)
    return coo_matrix(
        (np.concatenate([wgt, wgt]), (np.concatenate([r, c]), np.concatenate([c, r]))),
        shape=(h * w, h * w),
    ).tocsr()


def shortest_grid_path(
    free_mask: np.ndarray,
    geometry: GridGeometry,
    start_xy: tuple[float, float],
    goal_xy: tuple[float, float],
) -> tuple[np.ndarray, float]:
    """Shortest 8-connected path of free cells from the start's cell to the goal's cell.

    Returns the cell centres (K, 2) in m and the length in m; ``(empty (0, 2), inf)`` when the
    start or goal lies outside the map or on a blocked cell, or no path exists.
    """
    from scipy.sparse.csgraph import dijkstra

    free = np.asarray(free_mask, dtype=bool)
    if free.shape != geometry.shape:
        raise ValueError(f"free mask of shape {free.shape} on a grid of shape {geometry.shape}")
    h, w = free.shape
    cells = geometry.world_to_cell(np.array([start_xy, goal_xy], dtype=float))
    inside = geometry.contains(np.array([start_xy, goal_xy], dtype=float))
    if not inside.all() or not free[cells[0, 0], cells[0, 1]] or not free[cells[1, 0], cells[1, 1]]:
        return np.zeros((0, 2)), math.inf
    start = int(cells[0, 0] * w + cells[0, 1])
    goal = int(cells[1, 0] * w + cells[1, 1])
    dist, pred = dijkstra(
        grid_graph(free, geometry.resolution_m), indices=start, return_predecessors=True
    )
    if not np.isfinite(dist[goal]):
        return np.zeros((0, 2)), math.inf
    chain = [goal]
    while chain[-1] != start:
        chain.append(int(pred[chain[-1]]))
    chain.reverse()
    rc = np.stack(np.divmod(np.asarray(chain), w), axis=1)
    return geometry.cell_to_world(rc), float(dist[goal])
