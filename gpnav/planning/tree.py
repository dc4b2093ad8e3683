"""The RRT* tree and its growth over the local traversability map (paper, Methodology C).

Samples are uniform in the map's extent; with probability ``goal_bias`` the sample is the goal
(or, for a goal outside the map, a point towards it on the map's frontier,
``gpnav.planning.frontier``). A node is lifted to 3D with the elevation map, z_n = M_h[x_n, y_n].
The new node is steered at most ``step_m`` from its nearest extendable node n_l, and the segment
n_l -> n_new is resampled at no more than the map resolution; each sample is the centre of a
footprint window m_delta (``robot.planner_footprint_cells``), where n_coll counts the cells with
tau > tau_crit:

* all samples n_coll = 0: traversable. If n_new is a frontier node (V_F,
  ``gpnav.planning.frontier``) it joins the tree as a leaf that is never extended.
* some sample n_coll > coll_max: an edge node (V_E), kept for output, not added to the tree (that
  branch stops). It is placed at the first sample whose n_coll exceeds coll_max, i.e. where the
  footprint enters the non-traversable area, which is the obstacle boundary.
* otherwise (0 < n_coll <= coll_max somewhere): rejected, not an edge node.

The segment checks and costs are ``gpnav.planning.segments``; frontier nodes, and the nodes
beyond the map, ``gpnav.planning.frontier``.

Choose-parent and rewire use the neighbours within

    r_n = min(near_radius_m, gamma * sqrt(log n / n)),  gamma = 2 sqrt(3/2) sqrt(A / pi)

(Karaman and Frazzoli's RRT* radius for d = 2, A the map area; the nearest node is always a
candidate). Every neighbour segment is checked with one vectorised look-up. The edge cost is the
3D length along the terrain (sampled as above) times ``1 + traversability_cost * mean tau``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from gpnav.config import PlannerConfig
from gpnav.planning.footprint import FootprintGrid
from gpnav.planning.frontier import Frontier
from gpnav.planning.segments import samples_for, segment_cells, segment_cost, tree_samples

_FAR = 1e18  # coordinate of nodes that may not be extended (frontier nodes) in the nearest query


class Tree:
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


@dataclass
class Growth:
    """The fixed inputs of one RRT* run, unpacked once for the iteration loop."""

    grid: FootprintGrid
    tree: Tree
    step_m: float
    radius_max_m: float
    gamma: float  # of the shrinking near radius
    coll_max: int
    tau_weight: float
    t: np.ndarray  # sample fractions of every tree edge (``tree_samples``)
    t_step: list[float]  # sample fractions of the scalar walk of a new segment
    counts: list[int]  # grid.counts, as Python ints for the scalar walk
    rule: Frontier  # frontier nodes, and nodes beyond the map
    elevation: list[float]
    edges: list[tuple[float, float, float]] = field(default_factory=list)

    @classmethod
    def start(
        cls,
        grid: FootprintGrid,
        tree: Tree,
        planner: PlannerConfig,
        rule: Frontier | None = None,
    ) -> Growth:
        """``rule`` defaults to ``planner.frontier_rule`` around the tree's root (the robot)."""
        g = grid.geometry
        if rule is None:
            rule = Frontier(planner, grid, np.array([tree.x[0], tree.y[0]]))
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
            t_step=samples_for(float(planner.step_m), g.resolution_m).tolist(),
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
        (the rule of ``segment_cells``, as a scalar walk: most iterations end here).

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
        idx, worst = segment_cells(self.grid, tree.w[near], w_new, self.t)
        feasible = worst == 0
        feasible[np.searchsorted(near, i_near)] = True  # decided by ``_extend``
        seg = segment_cost(self.grid, idx, dist[near], self.tau_weight)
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


def grow(
    grid: FootprintGrid,
    tree: Tree,
    goal_sample: np.ndarray,
    planner: PlannerConfig,
    rng: np.random.Generator,
    rule: Frontier | None = None,
) -> list[tuple[float, float, float]]:
    """Run the RRT* iterations on ``tree``; returns the edge nodes (x, y, z).

    The samples are drawn up front (uniform in the map, the goal with ``goal_bias``); each
    iteration is ``Growth.iterate``.
    """
    xmin, xmax, ymin, ymax = grid.geometry.extent_m
    n_iter = int(planner.iterations)
    span = np.array([xmax - xmin, ymax - ymin]) * (1.0 - 1e-9)
    samples = rng.random((n_iter, 2)) * span + np.array([xmin, ymin])
    samples[rng.random(n_iter) < planner.goal_bias] = goal_sample
    growth = Growth.start(grid, tree, planner, rule)
    for sx, sy in samples.tolist():
        growth.iterate(sx, sy)
    return growth.edges
