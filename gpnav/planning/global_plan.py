"""The putn-like global plan: a path over the observed cells of a global traversability map.

Part of the re-implementation of the idea of PUTN (Jian et al. 2022; see
gpnav.mapping.global_map for the map and its plane-fitting traversability). The search is the
8-connected grid search of gpnav (``SearchTree``) over the cells whose planner footprint
holds no blocked cell, where a cell is blocked when tau > tau_crit or it is unknown (not assessed:
where nothing was observed there is no plane, so, as in PUTN, no traversable surface), then
line-of-sight shortcutting over the same cells.

With the goal not (yet) reachable, the path leads to the reachable cell an A* search through the
unknown would pass: the least path length g plus straight distance h to the goal over the
reachable cells at the edge of what was observed (next to an unknown region of at least
``min_unknown_m2``, so holes such as the gaps between LiDAR rings are no edge, and at least
``min_subgoal_m`` from the robot; ties within a cell go to the smaller h). The trial replans as
the map grows.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from gpnav.grid import GridGeometry
from gpnav.planning.footprint import blocked_count_image
from gpnav.planning.gridsearch import SearchTree, shortcut_on_mask


@dataclass
class GlobalPlan:
    """A path (K, 2, fixed frame, m) from the start to the goal, its cost, and the masks used."""

    path_xy: np.ndarray
    cost: float
    plannable: np.ndarray  # H x W bool: footprint free of blocked (or unknown) cells
    unknown: np.ndarray  # H x W bool: not assessed
    goal_reached: bool = True  # False: the path ends at the edge of the observed map


def _towards_goal(
    tree: SearchTree,
    unknown: np.ndarray,
    goal: np.ndarray,
    half_footprint_cells: int,
    min_subgoal_m: float,
    min_unknown_m2: float,
) -> np.ndarray | None:
    """The sub-goal (x, y) at the edge of the observed map (module docstring), or None: the
    cell of ``tree`` (the search from the robot) that an A* search through the unknown picks."""
    geometry, start, dist = tree.geometry, tree.start_xy, tree.dist
    w = unknown.shape[1]
    xs, ys = geometry.cell_centres()
    to_goal = np.hypot(xs - goal[0], ys - goal[1]).ravel()
    away = np.hypot(xs - start[0], ys - start[1]).ravel() >= min_subgoal_m
    reachable = np.isfinite(dist) & away
    labels, _ = ndimage.label(unknown, np.ones((3, 3), bool))
    sizes = np.bincount(labels.ravel())
    sizes[0] = 0
    open_unknown = sizes[labels] * geometry.resolution_m**2 >= min_unknown_m2
    edge = ndimage.binary_dilation(
        open_unknown, np.ones((3, 3), bool), iterations=half_footprint_cells + 1
    ).ravel()
    if not (reachable & edge).any():  # all observed and closed in: as near as it gets
        edge = np.ones_like(edge)
    total = np.where(reachable & edge, dist + to_goal, np.inf)
    if not np.isfinite(total.min()):
        return None
    ties = np.flatnonzero(total <= total.min() + geometry.resolution_m)
    best = int(ties[np.argmin(to_goal[ties])])
    return geometry.cell_to_world(np.array([best // w, best % w]))


def plan_global(
    tau: np.ndarray,
    geometry: GridGeometry,
    start_xy: tuple[float, float],
    goal_xy: tuple[float, float],
    tau_crit: float,
    footprint_cells: int,
    min_subgoal_m: float = 1.0,
    min_unknown_m2: float = 4.0,
) -> GlobalPlan | None:
    """Shortest path to the goal over the observed global map (module docstring), or towards it
    to the edge of what was observed; None when the robot can go nowhere.

    ``tau`` is H x W with NaN for unknown cells. The robot's own footprint counts as free.
    """
    unknown = ~np.isfinite(tau)
    blocked = unknown | (tau > tau_crit)
    start = np.asarray(start_xy, float)
    goal = np.asarray(goal_xy, float)
    if not geometry.contains(start):
        return None
    sr, sc = geometry.world_to_cell(start)
    lo = footprint_cells // 2
    blocked[
        max(sr - lo, 0) : sr - lo + footprint_cells, max(sc - lo, 0) : sc - lo + footprint_cells
    ] = False
    plannable = blocked_count_image(blocked, footprint_cells) == 0
    if not plannable[sr, sc]:
        return None
    tree = SearchTree(plannable, geometry, (float(start[0]), float(start[1])))
    path, cost = tree.path_to((float(goal[0]), float(goal[1])), exact_ends=True)
    reached = bool(np.isfinite(cost))
    if not reached:  # the same search: the nearest reachable edge of the observed map
        target = _towards_goal(tree, unknown, goal, lo, min_subgoal_m, min_unknown_m2)
        if target is None:
            return None
        path, cost = tree.path_to((float(target[0]), float(target[1])), exact_ends=True)
        if not np.isfinite(cost):
            return None
    return GlobalPlan(
        shortcut_on_mask(plannable, geometry, path), cost, plannable, unknown, reached
    )
