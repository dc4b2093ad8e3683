"""The putn-like global plan: a shortest path to the goal over a global traversability map.

Part of the re-implementation of the idea of PUTN (Jian et al. 2022; see
gpnav.mapping.global_map for the map and its plane-fitting traversability). The search is the
8-connected grid search of gpnav (``shortest_grid_path``) over the cells whose planner footprint
holds no blocked cell (assessed and tau > tau_crit); unknown cells are optimistic but penalised
(a move costs its length times the mean over its two cells of 1 for a known cell and
``1 + unknown_cost`` for an unknown one), then line-of-sight shortcutting over the same cells.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gpnav.grid import GridGeometry
from gpnav.planning.footprint import blocked_count_image
from gpnav.planning.gridsearch import shortcut_on_mask, shortest_grid_path


@dataclass
class GlobalPlan:
    """A path (K, 2, fixed frame, m) from the start to the goal, its cost, and the masks used."""

    path_xy: np.ndarray
    cost: float
    plannable: np.ndarray  # H x W bool: footprint free of blocked cells
    unknown: np.ndarray  # H x W bool: not assessed


def plan_global(
    tau: np.ndarray,
    geometry: GridGeometry,
    start_xy: tuple[float, float],
    goal_xy: tuple[float, float],
    tau_crit: float,
    footprint_cells: int,
    unknown_cost: float,
) -> GlobalPlan | None:
    """Shortest path to the goal over the global map (module docstring); None without one.

    ``tau`` is H x W with NaN for unknown cells. The robot's own footprint counts as free.
    """
    unknown = ~np.isfinite(tau)
    blocked = ~unknown & (tau > tau_crit)
    start = np.asarray(start_xy, float)
    goal = np.asarray(goal_xy, float)
    if not geometry.contains(np.stack([start, goal])).all():
        return None
    sr, sc = geometry.world_to_cell(start)
    lo = footprint_cells // 2
    blocked[
        max(sr - lo, 0) : sr - lo + footprint_cells, max(sc - lo, 0) : sc - lo + footprint_cells
    ] = False
    plannable = blocked_count_image(blocked, footprint_cells) == 0
    penalty = (1.0 + unknown_cost * unknown).ravel()
    path, cost = shortest_grid_path(
        plannable,
        geometry,
        (float(start[0]), float(start[1])),
        (float(goal[0]), float(goal[1])),
        edge_cost=lambda a, b, step_m: step_m * 0.5 * (penalty[a] + penalty[b]),
        exact_ends=True,
    )
    if not np.isfinite(cost):
        return None
    return GlobalPlan(shortcut_on_mask(plannable, geometry, path), cost, plannable, unknown)
