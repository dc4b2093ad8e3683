"""Shortest paths over grid cells (Dijkstra, 8-connected) and line of sight over a cell mask.

The one grid search of gpnav: the oracle's shortest safe path, the putn-like global plan and the
planner benchmark's reference all search a ``SearchTree`` (``shortest_grid_path`` for one goal),
with their own edge cost.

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


class SearchTree:
    """The shortest-path tree of one Dijkstra from a start cell: ``dist`` (H * W,) costs from the
    start (inf where unreachable) and the paths to any cell (``path_to``), so several goals of one
    start (a goal, then a sub-goal) cost one search."""

    def __init__(
        self,
        free_mask: np.ndarray,
        geometry: GridGeometry,
        start_xy: tuple[float, float],
        edge_cost: EdgeCost | None = None,
    ) -> None:
        from scipy.sparse.csgraph import dijkstra

        self.free = np.asarray(free_mask, dtype=bool)
        if self.free.shape != geometry.shape:
            raise ValueError(
                f"free mask of shape {self.free.shape} on a grid of shape {geometry.shape}"
            )
        self.geometry = geometry
        self.start_xy = np.asarray(start_xy, dtype=float)
        h, w = self.free.shape
        self.dist = np.full(h * w, math.inf)
        self.start = -1
        if not self._free(self.start_xy):
            return
        r, c = geometry.world_to_cell(self.start_xy)
        self.start = int(r * w + c)
        self.dist, self._pred = dijkstra(
            grid_graph(self.free, geometry.resolution_m, edge_cost),
            directed=False,
            indices=self.start,
            return_predecessors=True,
        )

    def _free(self, xy: np.ndarray) -> bool:
        if not self.geometry.contains(xy):
            return False
        r, c = self.geometry.world_to_cell(xy)
        return bool(self.free[r, c])

    def path_to(
        self, goal_xy: tuple[float, float], exact_ends: bool = False
    ) -> tuple[np.ndarray, float]:
        """Cell centres (K, 2) in m of the cheapest path to the goal's cell and its cost;
        ``(empty (0, 2), inf)`` when start or goal lie outside the map or on a blocked cell, or
        no path exists. With ``exact_ends`` the first and last vertices are the start and the
        goal themselves (two vertices when both lie in one cell)."""
        goal_xy = np.asarray(goal_xy, dtype=float)
        if self.start < 0 or not self._free(goal_xy):
            return np.zeros((0, 2)), math.inf
        w = self.free.shape[1]
        r, c = self.geometry.world_to_cell(goal_xy)
        goal = int(r * w + c)
        if not np.isfinite(self.dist[goal]):
            return np.zeros((0, 2)), math.inf
        chain = [goal]
        while chain[-1] != self.start:  # walks the path (K cells), not the grid
            chain.append(int(self._pred[chain[-1]]))
        chain.reverse()
        path = self.geometry.cell_to_world(np.stack(np.divmod(np.asarray(chain), w), axis=1))
        if exact_ends:
            path = np.vstack([self.start_xy[None], path[1:-1], goal_xy[None]])
        return path, float(self.dist[goal])


def shortest_grid_path(
    free_mask: np.ndarray,
    geometry: GridGeometry,
    start_xy: tuple[float, float],
    goal_xy: tuple[float, float],
    edge_cost: EdgeCost | None = None,
    exact_ends: bool = False,
) -> tuple[np.ndarray, float]:
    """Cheapest 8-connected path of free cells from the start's cell to the goal's cell
    (``SearchTree.path_to``): the cell centres (K, 2) in m and the cost (the length in m by
    default); ``(empty (0, 2), inf)`` when there is none."""
    return SearchTree(free_mask, geometry, start_xy, edge_cost).path_to(goal_xy, exact_ends)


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
