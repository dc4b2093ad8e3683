"""A global elevation map, plane-fitting traversability and a plan over it: putn-like.

A re-implementation of the idea of PUTN (Jian et al. 2022, "PUTN: A Plane-fitting based Uneven
Terrain Navigation Framework"), not PUTN itself: every scan of a trial, moved into the fixed frame
with the localisation's pose, is binned into one grid over the terrain's whole extent; a plane is
fitted to the observed cells of the window around each cell; and a path to the final goal is
searched over that map and replanned as it grows.

Traversability of a cell, from the least-squares plane z = a x + b y + c over the observed cells
of its ``plane_window_cells`` window (needs ``min_plane_cells`` of them, else the cell is unknown):

- inclination = atan(|(a, b)|) (PUTN's "slope"; the ``flatness`` layer, the paper's M_f),
- roughness = RMS residual of the observed cells to the plane, m (PUTN's "flatness"),
- sparsity = share of unobserved cells in the window,

    tau = clip(w_i inclination / slope_crit + w_r roughness / roughness_crit
               + w_s sparsity / sparsity_crit, 0, 1),

and tau = 1 where inclination > slope_crit or roughness > roughness_crit (PUTN's hard limits).

The limits are gp-rrt's: the robot's critical slope (``robot.slope_crit_rad``) for the plane's
inclination and the planner's ``tau_crit`` and footprint.

Planning (``plan_global``): 8-connected Dijkstra over cells whose planner footprint holds no
blocked cell, where a cell is blocked when tau > tau_crit or it is unknown (not assessed: where
nothing was observed there is no plane, so, as in PUTN, no traversable surface), then
line-of-sight shortcutting over the same cells. With the goal not (yet) reachable, the path leads
to the reachable cell that an A* search through the unknown would pass: the least path length g
plus straight distance h to the goal over the reachable cells at the edge of what was observed
(next to an unknown region of at least ``min_unknown_m2``, at least ``min_subgoal_m`` away; ties
within a cell broken by the smaller h); the trial replans as the map grows.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import ndimage
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from gpnav.config import BaselineConfig, RobotProfile
from gpnav.errors import ConfigError
from gpnav.grid import GridGeometry
from gpnav.planning.footprint import blocked_count_image
from gpnav.planning.paths import shortcut

_MOVES = ((0, 1), (1, 0), (1, 1), (1, -1))  # half of the 8-neighbourhood; edges are symmetric


class GlobalElevationMap:
    """Running per-cell statistics (count, sum, max of z) of fixed-frame points on ``geometry``."""

    def __init__(self, geometry: GridGeometry, statistic: str = "mean") -> None:
        if statistic not in ("mean", "max"):
            raise ConfigError(f"baselines.statistic: unknown {statistic!r} (known: mean, max)")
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


def _visible(mask: np.ndarray, geometry: GridGeometry, a: np.ndarray, bs: np.ndarray) -> np.ndarray:
    """Whether each segment a -> bs[j] stays on ``mask`` cells (sampled every quarter cell)."""
    length = np.linalg.norm(bs - a, axis=1)
    s = max(2, int(math.ceil(length.max(initial=0.0) / (geometry.resolution_m / 4))) + 1)
    t = np.linspace(0.0, 1.0, s)
    pts = a[None, None, :] + t[None, :, None] * (bs - a)[:, None, :]
    rc = geometry.world_to_cell(pts)
    inside = geometry.contains(pts)
    rc = np.where(inside[..., None], rc, 0)
    return (inside & mask[rc[..., 0], rc[..., 1]]).all(axis=1)


def shortcut_path(mask: np.ndarray, geometry: GridGeometry, path_xy: np.ndarray) -> np.ndarray:
    """Line-of-sight shortcutting of a polyline (K, 2) over ``mask`` cells."""
    return shortcut(path_xy, lambda a, bs: _visible(mask, geometry, a, bs))


@dataclass
class GlobalPlan:
    """A path (K, 2, fixed frame, m) from the start to the goal, its cost, and the masks used."""

    path_xy: np.ndarray
    cost: float
    plannable: np.ndarray  # H x W bool: footprint free of blocked (or unknown) cells
    unknown: np.ndarray  # H x W bool: not assessed
    goal_reached: bool = True  # False: the path ends at the edge of the observed map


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

    ``tau`` is H x W with NaN for unknown cells. The robot's own footprint counts as free. A
    sub-goal lies at least ``min_subgoal_m`` from the start, next to an unknown region of at least
    ``min_unknown_m2`` (smaller holes in the observed ground, such as the gaps between LiDAR rings,
    are no edge of the map).
    """
    unknown = ~np.isfinite(tau)
    blocked = unknown | (tau > tau_crit)
    start = np.asarray(start_xy, float)
    goal = np.asarray(goal_xy, float)
    if not geometry.contains(start):
        return None
    (sr, sc), (gr, gc) = geometry.world_to_cell(np.stack([start, goal]))
    lo = footprint_cells // 2
    blocked[
        max(sr - lo, 0) : sr - lo + footprint_cells, max(sc - lo, 0) : sc - lo + footprint_cells
    ] = False
    plannable = blocked_count_image(blocked, footprint_cells) == 0
    if not plannable[sr, sc]:
        return None
    h, w = plannable.shape
    index = np.arange(h * w).reshape(h, w)
    rows, cols, costs = [], [], []
    for dr, dc in _MOVES:
        r0, r1 = 0, h - dr
        c0, c1 = max(0, -dc), w - max(0, dc)
        a = (slice(r0, r1), slice(c0, c1))
        b = (slice(r0 + dr, r1 + dr), slice(c0 + dc, c1 + dc))
        ok = plannable[a] & plannable[b]
        if dr and dc:
            ok &= plannable[r0 + dr : r1 + dr, c0:c1] & plannable[r0:r1, c0 + dc : c1 + dc]
        rows.append(index[a][ok])
        cols.append(index[b][ok])
        costs.append(np.full(int(ok.sum()), geometry.resolution_m * math.hypot(dr, dc)))
    graph = coo_matrix(
        (np.concatenate(costs), (np.concatenate(rows), np.concatenate(cols))), shape=(h * w, h * w)
    ).tocsr()
    s_i = int(index[sr, sc])
    dist, pred = dijkstra(graph, directed=False, indices=s_i, return_predecessors=True)
    inside = 0 <= gr < h and 0 <= gc < w
    reached = inside and bool(np.isfinite(dist[gr * w + gc]))
    if reached:
        g_i = int(gr * w + gc)
    else:  # towards the goal: least g + h over the reachable edge cells, then the smaller h
        xs, ys = geometry.cell_centres()
        to_goal = np.hypot(xs - goal[0], ys - goal[1]).ravel()
        away = np.hypot(xs - start[0], ys - start[1]).ravel() >= min_subgoal_m
        reachable = np.isfinite(dist) & away
        labels, _ = ndimage.label(unknown, np.ones((3, 3), bool))
        sizes = np.bincount(labels.ravel())
        sizes[0] = 0
        open_unknown = sizes[labels] * geometry.resolution_m**2 >= min_unknown_m2
        grown = ndimage.binary_dilation(open_unknown, np.ones((3, 3), bool), iterations=lo + 1)
        edge = grown.ravel()
        if not (reachable & edge).any():  # all observed and closed in: as near as it gets
            edge = np.ones_like(edge)
        total = np.where(reachable & edge, dist + to_goal, np.inf)
        if not np.isfinite(total.min()):
            return None
        ties = np.flatnonzero(total <= total.min() + geometry.resolution_m)
        g_i = int(ties[np.argmin(to_goal[ties])])
        goal = geometry.cell_to_world(np.array([g_i // w, g_i % w]))
    chain = [g_i]
    while chain[-1] != s_i:  # walks the path (K cells), not the grid
        chain.append(int(pred[chain[-1]]))
    cells = np.array(chain[::-1])
    centres = geometry.cell_to_world(np.stack([cells // w, cells % w], axis=-1))
    path = np.vstack([start, centres[1:-1], goal]) if len(cells) > 1 else np.stack([start, goal])
    return GlobalPlan(
        shortcut_path(plannable, geometry, path), float(dist[g_i]), plannable, unknown, reached
    )
