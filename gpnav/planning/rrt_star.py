"""RRT* over the local traversability map with footprint checks (paper, Methodology C and D).

Samples are uniform in the map's extent; with probability ``goal_bias`` the sample is the goal
(or, for a goal outside the map, a point towards it on the map's frontier; see below). A node is
lifted to 3D with the elevation map, z_n = M_h[x_n, y_n]. The new node is steered at most
``step_m`` from its nearest extendable node n_l, and the segment n_l -> n_new is resampled at no
more than the map resolution; each sample is the centre of a footprint window m_delta
(``robot.planner_footprint_cells``), where n_coll counts the cells with tau > tau_crit:

* all samples n_coll = 0: traversable. If n_new is a frontier node (V_F, see below) it joins the
  tree as a leaf that is never extended.
* some sample n_coll > coll_max: an edge node (V_E), kept for output, not added to the tree (that
  branch stops). It is placed at the first sample whose n_coll exceeds coll_max, i.e. where the
  footprint enters the non-traversable area, which is the obstacle boundary.
* otherwise (0 < n_coll <= coll_max somewhere): rejected, not an edge node.

Frontier nodes (``planner.frontier_rule``). The paper adds n_new to V_F when "m_delta centred on
n_new lies outside the local map" and, for sub-goal selection, "considers the local map as a circle
around the robot with a radius r equal to half the map width" (Sec. III-C, III-D). The authors'
planner works on that circle: a new node beyond it is dropped before any check, and a frontier node
is one near the circle and ahead of the robot. gpnav's default ``circle`` rule follows it: with d
the node's distance from the robot (``start_xy``) and x its coordinate along the map's x axis (the
robot's heading in a gpnav map, whose yaw stays in the sensor frame) relative to the robot,

* d > r: rejected (never sampled into the tree, not an edge node);
* r - ``frontier_band_m`` <= d <= r and x > ``frontier_min_x_m`` (-0.25 m): a frontier node;
* otherwise an ordinary node.

So a sub-goal never lies behind the robot, where at a ridge the distance-to-goal term would be
nearly as good as ahead and the robot would shuttle between the two. The goal counts as inside the
map when d <= r; a goal outside is sampled (``goal_bias``, 5 % of the samples, after the authors'
code) on the ray from the robot to it, in the middle of the band. ``square`` is the paper's literal
rule: n_new is a frontier node when its footprint window leaves the square map, in any direction,
and the goal is sampled where the ray from the map centre leaves the map.

Samples at most one cell apart can still cut the corner of a third cell when both the row and the
column change between them; the two cells of such a corner are checked too (conservative by at
most one cell), so no cell under the centre line escapes the check. They make a segment
untraversable but never create an edge node, which needs the footprint at a sample itself.

Choose-parent and rewire use the neighbours within

    r_n = min(near_radius_m, gamma * sqrt(log n / n)),  gamma = 2 sqrt(3/2) sqrt(A / pi)

(Karaman and Frazzoli's RRT* radius for d = 2, A the map area; the nearest node is always a
candidate). Every neighbour segment is checked with one vectorised look-up. The edge cost is the
3D length along the terrain (sampled as above) times ``1 + traversability_cost * mean tau``.

After ``iterations`` iterations: if the goal lies in the map and a non-frontier node within
``goal_tolerance_m`` connects to it feasibly, the path ends exactly at the goal, attached to the
cheapest such node. Otherwise the sub-goal is

    g* = argmin_{n_i in V_F} alpha1 D(n_i) + alpha2 E(n_i),
    D = norm(||G - n_i||),  E = norm(|r - ||n_i - c|||),

with r half the map width, c the robot (``circle``) or the map centre (``square``; the robot in a
gpnav map) and norm the min-max
normalisation over V_F (v - min) / (max - min), 0 when all values are equal. With neither a path
nor a frontier node the status is "no traversable path". With ``shortcut`` the path is shortened
greedily (from each waypoint, the farthest later one reachable by a feasible straight segment) and
resampled at ``step_m``.
"""

from __future__ import annotations

import math
import time
import typing
from dataclasses import dataclass, field

import numpy as np

from gpnav.config import FrontierRule, PlannerConfig, RobotProfile
from gpnav.errors import ConfigError, InputError
from gpnav.mapping.local_map import LocalMap
from gpnav.planning.footprint import FootprintGrid
from gpnav.planning.paths import densify, shortcut

STATUS_GOAL = "goal"
STATUS_SUBGOAL = "subgoal"
STATUS_NONE = "no traversable path"

_FAR = 1e18  # coordinate of nodes that may not be extended (frontier nodes) in the nearest query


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


def _segment_cells(
    grid: FootprintGrid, a: np.ndarray, b: complex | np.ndarray, t: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Cells of segments a -> b sampled at fractions ``t``, and the worst n_coll of each.

    a (k,) and b (scalar or (k,)) are points in cell units, ``column + 0.5 + i (row + 0.5)`` as
    complex numbers (``_to_cell_units``), so truncating the real and imaginary parts gives the
    cell; they must lie in [0, W] x [0, H]. Returns the flat cell index of every sample
    (k, len(t)) and the largest n_coll over each segment's samples (k,). Two samples at most one
    cell apart in x and in y may still cut the corner of a third cell when both indices change;
    the two cells of that corner count too, so every cell the centre line passes is checked
    (conservative by at most one cell at such corners). The scalar walk of ``_Growth._extend``
    applies the same rule sample by sample.
    """
    p = a[:, None] + (b - a)[:, None] * t
    col = p.real.astype(np.int64)
    row = p.imag.astype(np.int64) * grid.stride
    idx = row + col
    cells = np.concatenate((idx, row[:, :-1] + col[:, 1:], row[:, 1:] + col[:, :-1]), axis=1)
    return idx, grid.counts[cells].max(axis=1)


def _segment_cost(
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


def _samples_for(length_m: float, resolution_m: float) -> np.ndarray:
    """Fractions 0..1 that resample a segment of ``length_m`` at no more than the resolution."""
    return np.linspace(0.0, 1.0, max(int(math.ceil(length_m / (0.999 * resolution_m))), 1) + 1)


def tree_samples(planner: PlannerConfig, resolution_m: float) -> np.ndarray:
    """The sample fractions of every tree edge: no edge is longer than ``max(step, near radius)``
    (a new node is steered at most ``step_m`` from its nearest node, and choose-parent and rewire
    join neighbours within the near radius), so one resampling serves them all."""
    return _samples_for(max(float(planner.step_m), float(planner.near_radius_m)), resolution_m)


def _to_cell_units(grid: FootprintGrid, xy: np.ndarray) -> np.ndarray:
    """Points (k, 2) in m as complex cell units (``_segment_cells``), clamped to the map."""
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
    feasible, idx, length = _feasible_segments(grid, a, b, t)
    return feasible, _segment_cost(grid, idx, length, tau_weight), idx


def _feasible_segments(
    grid: FootprintGrid, a: np.ndarray, b: np.ndarray, t: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``check_segments`` without the cost: feasibility, sampled cells and lengths (m)."""
    length = np.hypot(*(b - a).T)
    if t is None:
        t = _samples_for(float(length.max(initial=0.0)), grid.geometry.resolution_m)
    idx, worst = _segment_cells(grid, _to_cell_units(grid, a), _to_cell_units(grid, b), t)
    return worst == 0, idx, length


class _Tree:
    """Preallocated node arrays of one RRT* run.

    Positions are kept as x, y in m, and as complex numbers (one subtraction and one absolute
    value give every distance): ``q = x + i y``; ``q_near``, the same with the frontier nodes
    moved far away, for the nearest query; and ``w``, in cell units, for the segment checks.
    """

    def __init__(
        self, capacity: int, start_xy: np.ndarray, start_z: float, grid: FootprintGrid
    ) -> None:
        g = grid.geometry
        inv = 1.0 / g.resolution_m
        self._to_u = (inv, 0.5 - g.origin_xy[0] * inv)
        self._to_v = (inv, 0.5 - g.origin_xy[1] * inv)
        self.x = np.empty(capacity)
        self.y = np.empty(capacity)
        self.q = np.empty(capacity, dtype=complex)
        self.w = np.empty(capacity, dtype=complex)  # int(w.real): the column, int(w.imag): row
        self.z = np.empty(capacity)
        self.q_near = np.full(capacity, complex(_FAR, _FAR))  # the nearest query's positions
        self.cost = np.empty(capacity)
        self.parent = np.full(capacity, -1, dtype=np.int64)
        self.frontier = np.zeros(capacity, dtype=bool)
        self.children: dict[int, list[int]] = {}
        self.n = 0
        self.add(float(start_xy[0]), float(start_xy[1]), start_z, -1, 0.0, False)

    def cell_units(self, x: float, y: float) -> complex:
        """(x, y) in m as ``column + 0.5 + i (row + 0.5)``, so truncation gives the cell."""
        return complex(x * self._to_u[0] + self._to_u[1], y * self._to_v[0] + self._to_v[1])

    def add(self, x: float, y: float, z: float, parent: int, cost: float, frontier: bool) -> int:
        i = self.n
        self.x[i], self.y[i], self.z[i] = x, y, z
        self.q[i] = complex(x, y)
        self.w[i] = self.cell_units(x, y)
        if not frontier:
            self.q_near[i] = self.q[i]
        self.frontier[i] = frontier
        self.parent[i] = parent
        self.cost[i] = cost
        if parent >= 0:
            self.children.setdefault(parent, []).append(i)
        self.n += 1
        return i

    def rewire(self, node: int, new_parent: int, new_cost: float) -> None:
        """Hang ``node`` under ``new_parent`` and lower the cost of its whole subtree."""
        self.children[int(self.parent[node])].remove(node)
        self.children.setdefault(new_parent, []).append(node)
        self.parent[node] = new_parent
        delta = self.cost[node] - new_cost
        stack = [node]
        while stack:
            j = stack.pop()
            self.cost[j] -= delta
            stack.extend(self.children.get(j, ()))

    def path_to(self, node: int) -> np.ndarray:
        """(K, 2) from the root to ``node``."""
        chain = []
        while node >= 0:
            chain.append(node)
            node = int(self.parent[node])
        chain.reverse()
        return np.stack([self.x[chain], self.y[chain]], axis=1)


FRONTIER_RULES = typing.get_args(FrontierRule)


class _FrontierRule:
    """Where the local map ends for the planner: frontier nodes, rejected nodes, the goal's sample.

    See the module docstring; ``circle`` after the paper's circle and the authors' planner,
    ``square`` the paper's literal footprint-leaves-the-map rule.
    """

    def __init__(self, planner: PlannerConfig, grid: FootprintGrid, robot_xy: np.ndarray) -> None:
        if planner.frontier_rule not in FRONTIER_RULES:
            raise ConfigError(
                f"planner.frontier_rule: unknown {planner.frontier_rule!r} "
                f"(known: {', '.join(FRONTIER_RULES)})"
            )
        g = grid.geometry
        self.circle = planner.frontier_rule == "circle"
        self.robot_x, self.robot_y = float(robot_xy[0]), float(robot_xy[1])
        self.radius_m = g.width * g.resolution_m / 2
        self.band_m = float(planner.frontier_band_m)
        inner = max(self.radius_m - self.band_m, 0.0)
        self.outer2, self.inner2 = self.radius_m**2, inner**2
        self.min_x_m = float(planner.frontier_min_x_m)
        self.border = grid.border.tolist()
        xmin, xmax, ymin, ymax = g.extent_m
        self.map_centre = np.array([(xmin + xmax) / 2, (ymin + ymax) / 2])

    @property
    def centre(self) -> np.ndarray:
        """The centre c of the sub-goal term E."""
        return np.array([self.robot_x, self.robot_y]) if self.circle else self.map_centre

    def beyond(self, x: float, y: float) -> bool:
        """A new node the planner drops: outside the circle (never, under the square rule)."""
        if not self.circle:
            return False
        dx, dy = x - self.robot_x, y - self.robot_y
        return dx * dx + dy * dy > self.outer2

    def is_frontier(self, x: float, y: float, cell: int) -> bool:
        """Whether a traversable new node at (x, y), in flat cell ``cell``, is a frontier node."""
        if not self.circle:
            return self.border[cell]
        dx, dy = x - self.robot_x, y - self.robot_y
        return dx * dx + dy * dy >= self.inner2 and dx > self.min_x_m

    def goal_inside(self, geometry, goal: np.ndarray) -> bool:
        """Whether the goal lies in the local map (the circle, or the square)."""
        if not self.circle:
            return bool(geometry.contains(goal))
        return math.hypot(goal[0] - self.robot_x, goal[1] - self.robot_y) <= self.radius_m

    def goal_sample(self, geometry, goal: np.ndarray, goal_in_map: bool) -> np.ndarray:
        """The goal, or a point towards it on the map's frontier."""
        if goal_in_map or not self.circle:
            return _goal_sample(geometry, goal, goal_in_map)
        robot = np.array([self.robot_x, self.robot_y])
        d = goal - robot
        return robot + d * (self.radius_m - self.band_m / 2) / max(float(np.hypot(*d)), 1e-12)


def _goal_sample(geometry, goal: np.ndarray, goal_in_map: bool) -> np.ndarray:
    """The goal, or where the ray from the map centre to the goal leaves the map."""
    if goal_in_map:
        return goal
    xmin, xmax, ymin, ymax = geometry.extent_m
    centre = np.array([(xmin + xmax) / 2, (ymin + ymax) / 2])
    d = goal - centre
    half = np.array([(xmax - xmin) / 2, (ymax - ymin) / 2]) * (1.0 - 1e-6)
    scale = np.min(half / np.maximum(np.abs(d), 1e-12))
    return centre + d * min(scale, 1.0)


@dataclass
class _Growth:
    """The fixed inputs of one RRT* run, unpacked once for the iteration loop."""

    grid: FootprintGrid
    tree: _Tree
    step_m: float
    radius_max_m: float
    gamma: float  # of the shrinking near radius
    coll_max: int
    tau_weight: float
    t: np.ndarray  # sample fractions of every tree edge (``tree_samples``)
    t_step: list[float]  # sample fractions of the scalar walk of a new segment
    counts: list[int]  # grid.counts, as Python ints for the scalar walk
    rule: _FrontierRule  # frontier nodes, and nodes beyond the map
    elevation: list[float]
    edges: list[tuple[float, float, float]] = field(default_factory=list)

    @classmethod
    def start(
        cls,
        grid: FootprintGrid,
        tree: _Tree,
        planner: PlannerConfig,
        rule: _FrontierRule | None = None,
    ) -> _Growth:
        """``rule`` defaults to ``planner.frontier_rule`` around the tree's root (the robot)."""
        g = grid.geometry
        if rule is None:
            rule = _FrontierRule(planner, grid, np.array([tree.x[0], tree.y[0]]))
        xmin, xmax, ymin, ymax = g.extent_m
        return cls(
            grid=grid,
            tree=tree,
            step_m=float(planner.step_m),
            radius_max_m=float(planner.near_radius_m),
            gamma=2.0 * math.sqrt(1.5) * math.sqrt((xmax - xmin) * (ymax - ymin) / math.pi),
            coll_max=int(planner.coll_max),
            tau_weight=float(planner.traversability_cost),
            t=tree_samples(planner, g.resolution_m),
            t_step=_samples_for(float(planner.step_m), g.resolution_m).tolist(),
            counts=grid.counts.tolist(),
            rule=rule,
            elevation=grid.elevation.tolist(),
        )

    def iterate(self, sx: float, sy: float) -> None:
        """One RRT* iteration towards the sample (sx, sy): steer, extend, choose-parent, rewire."""
        tree = self.tree
        n = tree.n
        d = np.abs(tree.q_near[:n] - complex(sx, sy))
        i_near = int(d.argmin())
        dn = float(d[i_near])
        if dn < 1e-9:
            return
        qx, qy = float(tree.x[i_near]), float(tree.y[i_near])
        f = self.step_m / dn if dn > self.step_m else 1.0
        nx, ny = qx + (sx - qx) * f, qy + (sy - qy) * f
        if self.rule.beyond(nx, ny):
            return
        w_new = tree.cell_units(nx, ny)
        k = self._extend(i_near, qx, qy, nx, ny, w_new)
        if k < 0:
            return
        rad = min(self.radius_max_m, self.gamma * math.sqrt(math.log(n + 1) / (n + 1)))
        near, feasible, seg = self._neighbourhood(nx, ny, w_new, i_near, rad)
        cost_near = tree.cost[near]
        through = np.where(feasible & ~tree.frontier[near], cost_near + seg, np.inf)
        jb = int(through.argmin())
        c_new = float(through[jb])
        is_frontier = self.rule.is_frontier(nx, ny, k)
        new = tree.add(nx, ny, self.elevation[k], int(near[jb]), c_new, is_frontier)
        if not is_frontier:
            self._rewire(new, c_new, near, cost_near, feasible, seg, jb)

    def _extend(
        self, i_near: int, qx: float, qy: float, nx: float, ny: float, w_new: complex
    ) -> int:
        """The segment nearest -> new, sample by sample, with the corner cells between samples
        (the rule of ``_segment_cells``, as a scalar walk: most iterations end here).

        Returns the flat cell of the new node when the segment is traversable; -1 when it is
        rejected, or when it ends in an edge node (recorded at the first sample whose footprint
        holds more than ``coll_max`` blocked cells).
        """
        tree, counts, stride = self.tree, self.counts, self.grid.stride
        w0 = complex(tree.w[i_near])
        u0, v0 = w0.real, w0.imag
        d = w_new - w0
        du, dv = d.real, d.imag
        worst, pr, pc, k = 0, -1, -1, -1
        for j, tj in enumerate(self.t_step):
            c, r = int(u0 + du * tj), int(v0 + dv * tj)
            k = r * stride + c
            n_coll = counts[k]
            if n_coll > self.coll_max:  # the footprint at this sample: an edge node here
                self.edges.append((qx + (nx - qx) * tj, qy + (ny - qy) * tj, self.elevation[k]))
                return -1
            if j and r != pr and c != pc:  # a corner cell makes the segment untraversable only
                n_coll = max(n_coll, counts[pr * stride + c], counts[r * stride + pc])
            if n_coll > worst:
                worst = n_coll
            pr, pc = r, c
        return k if worst == 0 else -1

    def _neighbourhood(
        self, nx: float, ny: float, w_new: complex, i_near: int, rad: float
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The nodes within ``rad`` of the new node (and the nearest one), whether each segment
        node -> new is traversable, and its cost: all segments at once, by the shared routine."""
        tree = self.tree
        n = tree.n
        dist = np.abs(tree.q[:n] - complex(nx, ny))
        in_range = dist <= rad
        in_range[i_near] = True
        near = in_range.nonzero()[0]
        idx, worst = _segment_cells(self.grid, tree.w[near], w_new, self.t)
        feasible = worst == 0
        feasible[np.searchsorted(near, i_near)] = True  # decided by ``_extend``
        seg = _segment_cost(self.grid, idx, dist[near], self.tau_weight)
        return near, feasible, seg

    def _rewire(
        self,
        new: int,
        c_new: float,
        near: np.ndarray,
        cost_near: np.ndarray,
        feasible: np.ndarray,
        seg: np.ndarray,
        parent_slot: int,
    ) -> None:
        """Hang every neighbour that is cheaper to reach through ``new`` under it (``cost_near``:
        the neighbours' costs before)."""
        better = feasible & (c_new + seg < cost_near - 1e-12)
        better[parent_slot] = False
        for j in better.nonzero()[0].tolist():
            self.tree.rewire(int(near[j]), new, c_new + float(seg[j]))


def _grow(
    grid: FootprintGrid,
    tree: _Tree,
    goal_sample: np.ndarray,
    planner: PlannerConfig,
    rng: np.random.Generator,
    rule: _FrontierRule | None = None,
) -> list[tuple[float, float, float]]:
    """Run the RRT* iterations on ``tree``; returns the edge nodes (x, y, z).

    The samples are drawn up front (uniform in the map, the goal with ``goal_bias``); each
    iteration is ``_Growth.iterate``.
    """
    xmin, xmax, ymin, ymax = grid.geometry.extent_m
    n_iter = int(planner.iterations)
    span = np.array([xmax - xmin, ymax - ymin]) * (1.0 - 1e-9)
    samples = rng.random((n_iter, 2)) * span + np.array([xmin, ymin])
    samples[rng.random(n_iter) < planner.goal_bias] = goal_sample
    growth = _Growth.start(grid, tree, planner, rule)
    for sx, sy in samples.tolist():
        growth.iterate(sx, sy)
    return growth.edges


def _connect_goal(
    grid: FootprintGrid, tree: _Tree, goal: np.ndarray, tolerance_m: float, tau_weight: float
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


def select_subgoal(
    frontier_xy: np.ndarray,
    goal_xy: np.ndarray,
    centre_xy: np.ndarray,
    radius_m: float,
    alpha_distance: float,
    alpha_edge: float,
    visited_xy: np.ndarray | None = None,
    alpha_visited: float = 0.0,
    visited_radius_m: float = 2.0,
) -> int:
    """Index of g* = argmin alpha1 D + alpha2 E (+ alpha3 V) over the frontier nodes (F, 2), D and
    E min-max normalised over them (see the module docstring).

    V, off unless ``alpha_visited`` > 0 (an extension, not in the paper), is how close a node lies
    to where the robot has already been (``visited_xy`` (K, 2), same frame):
    exp(-d^2 / (2 visited_radius_m^2)) of the distance d to the nearest visited point. It keeps a
    robot from shuttling between two sub-goals in front of an obstacle.
    """

    def norm(v: np.ndarray) -> np.ndarray:
        span = v.max() - v.min()
        return (v - v.min()) / span if span > 0 else np.zeros_like(v)

    dist_goal = np.hypot(*(goal_xy - frontier_xy).T)
    dist_circle = np.abs(radius_m - np.hypot(*(frontier_xy - centre_xy).T))
    score = alpha_distance * norm(dist_goal) + alpha_edge * norm(dist_circle)
    if alpha_visited > 0 and visited_xy is not None and len(visited_xy):
        d = np.min(np.linalg.norm(frontier_xy[:, None] - visited_xy[None], axis=-1), axis=1)
        score = score + alpha_visited * np.exp(-(d**2) / (2 * visited_radius_m**2))
    return int(np.argmin(score))


def _shortcut(grid: FootprintGrid, path: np.ndarray) -> np.ndarray:
    """Greedy shortcut over the footprint checks of ``grid``."""
    return shortcut(
        path, lambda a, bs: _feasible_segments(grid, np.broadcast_to(a, bs.shape), bs)[0]
    )


def _path_metrics(grid: FootprintGrid, path: np.ndarray, tau_weight: float) -> tuple[float, float]:
    """Cost and max traversability under the centre line of a polyline (K, 2), K >= 1."""
    if len(path) < 2:
        return 0.0, float(grid.traversability[grid.flat_index(path[:, 0], path[:, 1])].max())
    _, cost, idx = check_segments(grid, path[:-1], path[1:], tau_weight)
    return float(cost.sum()), float(grid.traversability[idx].max())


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
    return bool(_feasible_segments(grid, path[:-1], path[1:])[0].all())


def plan_path(
    local_map: LocalMap,
    goal_xy: tuple[float, float],
    planner: PlannerConfig,
    robot: RobotProfile,
    start_xy: tuple[float, float] = (0.0, 0.0),
    seed: int | None = None,
    visited_xy: np.ndarray | None = None,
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
    rule = _FrontierRule(planner, grid, start)
    goal_in_map = bool(g.contains(goal)) and rule.goal_inside(g, goal)
    start_in_map = bool(g.contains(start))
    start_z = (
        float(grid.elevation[grid.flat_index(start[:1], start[1:])][0]) if start_in_map else 0.0
    )
    tree = _Tree(int(planner.iterations) + 1, start, start_z, grid)
    edges: list[tuple[float, float, float]] = []
    if start_in_map and grid.counts[grid.flat_index(start[:1], start[1:])][0] == 0:
        edges = _grow(grid, tree, rule.goal_sample(g, goal, goal_in_map), planner, rng, rule)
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
        best = frontier_idx[
            select_subgoal(
                nodes[frontier_idx, :2],
                goal,
                rule.centre,
                rule.radius_m,
                planner.alpha_distance,
                planner.alpha_edge,
                visited_xy,
                planner.alpha_visited,
                planner.visited_radius_m,
            )
        ]
        status, path, subgoal = STATUS_SUBGOAL, tree.path_to(int(best)), nodes[best].copy()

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
