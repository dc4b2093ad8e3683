"""RRT* over the local traversability map with footprint checks (paper, Methodology C and D).

A plan grows an RRT* tree from the robot (``gpnav.planning.tree``: sampling, steering, edge nodes,
choose-parent and rewire), checks every segment's footprints (``gpnav.planning.segments``) and
ends at the goal or at a sub-goal among the frontier nodes (``gpnav.planning.frontier``).

After ``iterations`` iterations: if the goal lies in the map and a non-frontier node within
``goal_tolerance_m`` connects to it feasibly, the path ends exactly at the goal, attached to the
cheapest such node. Otherwise the path ends at the sub-goal g*, the frontier node that
``select_subgoal`` scores best (``gpnav.planning.frontier``). With neither a path nor a frontier
node the status is "no traversable path". With ``shortcut`` the path is shortened greedily (from
each waypoint, the farthest later one reachable by a feasible straight segment) and resampled at
``step_m``.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from gpnav.config import PlannerConfig, RobotProfile
from gpnav.errors import InputError
from gpnav.mapping.local_map import LocalMap
from gpnav.planning.footprint import FootprintGrid
from gpnav.planning.frontier import Frontier, select_subgoal
from gpnav.planning.paths import densify, shortcut
from gpnav.planning.segments import check_segments, feasible_segments, planner_grid
from gpnav.planning.tree import Tree, grow

STATUS_GOAL = "goal"
STATUS_SUBGOAL = "subgoal"
STATUS_NONE = "no traversable path"


@dataclass
class PlanResult:
    """One planning query. Arrays are in the map frame: x, y, z in m."""

    status: str  # "goal" | "subgoal" | "no traversable path"
    waypoints: np.ndarray  # (K, 3) from the robot (first) to the goal / sub-goal (last)
    goal_reached: bool
    subgoal: np.ndarray | None  # (3,)
    frontier_nodes: np.ndarray  # (F, 3)
    edge_nodes: np.ndarray  # (E, 3)
    nodes: np.ndarray  # (N, 3) the tree
    parents: np.ndarray  # (N,) index of each node's parent, -1 for the root
    iterations: int
    tree_size: int
    cost: float  # cost of the returned path (inf without one)
    max_traversability: float  # max tau of the cells under the path's centre line (nan without)
    time_s: float
    seed: int

    @property
    def ok(self) -> bool:
        """True with a path to the goal or a sub-goal."""
        return self.status != STATUS_NONE


def _connect_goal(
    grid: FootprintGrid, tree: Tree, goal: np.ndarray, tolerance_m: float, tau_weight: float
) -> int | None:
    """The cheapest non-frontier node within ``tolerance_m`` with a feasible segment to the goal."""
    n = tree.n
    d = np.hypot(tree.x[:n] - goal[0], tree.y[:n] - goal[1])
    cand = np.flatnonzero((d <= tolerance_m) & ~tree.frontier[:n])
    if cand.size == 0:
        return None
    a = np.stack([tree.x[cand], tree.y[cand]], axis=1)
    feasible, cost, _ = check_segments(grid, a, np.broadcast_to(goal, a.shape), tau_weight)
    total = np.where(feasible, tree.cost[cand] + cost, np.inf)
    best = int(total.argmin())
    return int(cand[best]) if np.isfinite(total[best]) else None


def _shortcut(grid: FootprintGrid, path: np.ndarray) -> np.ndarray:
    """Greedy shortcut over the footprint checks of ``grid``."""
    return shortcut(
        path, lambda a, bs: feasible_segments(grid, np.broadcast_to(a, bs.shape), bs)[0]
    )


def _path_metrics(grid: FootprintGrid, path: np.ndarray, tau_weight: float) -> tuple[float, float]:
    """Cost and max traversability under the centre line of a polyline (K, 2), K >= 1."""
    if len(path) < 2:
        return 0.0, float(grid.traversability[grid.flat_index(path[:, 0], path[:, 1])].max())
    _, cost, idx = check_segments(grid, path[:-1], path[1:], tau_weight)
    return float(cost.sum()), float(grid.traversability[idx].max())


def plan_path(
    local_map: LocalMap,
    goal_xy: tuple[float, float],
    planner: PlannerConfig,
    robot: RobotProfile,
    start_xy: tuple[float, float] = (0.0, 0.0),
    seed: int | None = None,
    visited_xy: np.ndarray | None = None,
    goal_cost: Callable[[np.ndarray], np.ndarray] | None = None,
) -> PlanResult:
    """Plan from ``start_xy`` towards ``goal_xy`` (both map frame, m) on ``local_map``.

    ``visited_xy`` (K, 2, map frame): where the robot has been, for the optional visited term of
    the sub-goal choice (``planner.alpha_visited``).

    Uses the layers ``traversability`` and ``elevation``. The same seed gives the same plan;
    ``seed=None`` takes ``planner.seed``. Never raises for an infeasible query: the status says
    "no traversable path" instead.
    """
    t0 = time.perf_counter()
    seed = int(planner.seed if seed is None else seed)
    goal = np.asarray(goal_xy, dtype=float).reshape(-1)
    start = np.asarray(start_xy, dtype=float).reshape(-1)
    if goal.shape != (2,) or not np.all(np.isfinite(goal)):
        raise InputError(f"goal must be two finite numbers, got {goal_xy!r}")
    if start.shape != (2,) or not np.all(np.isfinite(start)):
        raise InputError(f"start must be two finite numbers, got {start_xy!r}")
    missing = [k for k in ("traversability", "elevation") if k not in local_map.layers]
    if missing:
        raise InputError(f"map has no {', '.join(missing)} layer")
    if planner.iterations < 0 or planner.step_m <= 0 or robot.planner_footprint_cells < 1:
        raise InputError("planner needs iterations >= 0, step_m > 0 and a footprint >= 1 cell")
    g = local_map.geometry
    grid = planner_grid(
        local_map, planner, robot, tuple(start) if planner.clear_start_footprint else None
    )
    rng = np.random.default_rng(seed)
    rule = Frontier(planner, grid, start)
    goal_in_map = bool(g.contains(goal)) and rule.goal_inside(g, goal)
    start_in_map = bool(g.contains(start))
    start_z = (
        float(grid.elevation[grid.flat_index(start[:1], start[1:])][0]) if start_in_map else 0.0
    )
    tree = Tree(int(planner.iterations) + 1, start, start_z, grid)
    edges: list[tuple[float, float, float]] = []
    if start_in_map and grid.counts[grid.flat_index(start[:1], start[1:])][0] == 0:
        edges = grow(grid, tree, rule.goal_sample(g, goal, goal_in_map), planner, rng, rule)
    n = tree.n
    nodes = np.stack([tree.x[:n], tree.y[:n], tree.z[:n]], axis=1)
    frontier_idx = np.flatnonzero(tree.frontier[:n])
    tau_weight = float(planner.traversability_cost)

    status, path, subgoal = STATUS_NONE, np.zeros((0, 2)), None
    goal_parent = (
        _connect_goal(grid, tree, goal, planner.goal_tolerance_m, tau_weight)
        if goal_in_map and start_in_map
        else None
    )
    if goal_parent is not None:
        status, path = STATUS_GOAL, tree.path_to(goal_parent)
        if np.hypot(*(path[-1] - goal)) > 1e-9 or len(path) == 1:
            path = np.vstack([path, goal])
    elif frontier_idx.size:
        xy = nodes[frontier_idx, :2]
        if planner.subgoal_rule == "cost_to_go":
            remaining = goal_cost(xy) if goal_cost is not None else np.hypot(*(xy - goal).T)
            choice = int(np.argmin(tree.cost[frontier_idx] + remaining))
        else:
            choice = select_subgoal(
                xy,
                goal,
                rule.centre,
                rule.radius_m,
                planner.alpha_distance,
                planner.alpha_edge,
                visited_xy,
                planner.alpha_visited,
                planner.visited_radius_m,
            )
        best = int(frontier_idx[choice])
        status, path, subgoal = STATUS_SUBGOAL, tree.path_to(best), nodes[best].copy()

    cost, max_tau = math.inf, math.nan
    waypoints = np.zeros((0, 3))
    if len(path):
        if planner.shortcut and len(path) > 2:
            path = densify(_shortcut(grid, path), planner.step_m)
        cost, max_tau = _path_metrics(grid, path, tau_weight)
        z = grid.elevation[grid.flat_index(path[:, 0], path[:, 1])]
        waypoints = np.column_stack([path, z])
    return PlanResult(
        status=status,
        waypoints=waypoints,
        goal_reached=status == STATUS_GOAL,
        subgoal=subgoal,
        frontier_nodes=nodes[frontier_idx],
        edge_nodes=np.asarray(edges, dtype=float).reshape(-1, 3),
        nodes=nodes,
        parents=tree.parent[:n].copy(),
        iterations=int(planner.iterations),
        tree_size=int(n),
        cost=cost,
        max_traversability=max_tau,
        time_s=time.perf_counter() - t0,
        seed=seed,
    )
