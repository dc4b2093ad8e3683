"""Planner benchmark: RRT* iterations per second with footprint checks, and path quality.

1. Speed: ``plan_path`` (1,000 iterations, footprint checks, goal in the map) on random obstacle
   maps of 50 x 50 and 100 x 100 cells, side by side with a straightforward RRT* (Python list of
   nodes, linear nearest search, a Python loop over the footprint cells at every segment sample)
   in the same run. Target: >= 10,000 iterations/s (1,000 iterations within 100 ms).
2. Quality: the RRT* path length over the shortest footprint-feasible path of a grid search
   (8-connected Dijkstra over the cells whose footprint holds no blocked cell), median over 20
   random maps, with how many plans reached the goal, ended on a sub-goal or found no path (a
   plan that missed the goal counts as an infinite ratio). Target: <= 1.10.

"Goal in the map" is the planner's own local map: under the default ``circle`` frontier rule the
disc of half the map width around the start, less the frontier band (frontier nodes are never
extended, so nothing beyond them is reached); the queries' goals lie in that disc, and the grid
search is kept to it, so that both search the same ground.

3. With ``--against FILE``: another version of ``gpnav/planning/rrt_star.py`` (e.g. main's, from
   ``git show main:gpnav/planning/rrt_star.py > /tmp/rrt_star_main.py``) timed against this tree's
   in the same run, runs interleaved on the same maps and seeds, so a loaded machine slows both
   alike; the ratio is the figure to read.

Run: ``python benchmarks/bench_plan.py`` (``--quick`` for a smoke run). Single-threaded numpy.
"""

from __future__ import annotations

import importlib.util
import math
import statistics
import sys
from collections import Counter

import common
import numpy as np
from scipy.ndimage import gaussian_filter

from gpnav.config import PlannerConfig, RobotProfile  # noqa: E402
from gpnav.grid import GridGeometry  # noqa: E402
from gpnav.mapping.local_map import LocalMap  # noqa: E402
from gpnav.planning import plan_path  # noqa: E402
from gpnav.planning.gridsearch import shortest_grid_path  # noqa: E402
from gpnav.planning.segments import planner_grid  # noqa: E402


def random_map(cells: int, seed: int, resolution_m: float = 0.2) -> LocalMap:
    """Smoothed noise as traversability: blobs of obstacles over about a quarter of the map."""
    rng = np.random.default_rng(seed)
    field = gaussian_filter(rng.standard_normal((cells, cells)), sigma=cells / 25)
    field = (field - field.min()) / (field.max() - field.min())
    geometry = GridGeometry.centred(cells * resolution_m, cells * resolution_m, resolution_m)
    tau = np.where(field > np.quantile(field, 0.75), 1.0, 0.2 * field).astype(np.float32)
    return LocalMap(geometry, {"traversability": tau, "elevation": np.zeros_like(tau)})


def query(local_map: LocalMap, planner: PlannerConfig, robot: RobotProfile, seed: int):
    """A start and goal (cell centres) joined by a footprint-feasible grid path at least 3 m long,
    with start and goal free and the goal in the planner's local map (the disc around the start
    under the ``circle`` rule, the grid path kept to it); ``None`` when the map has none (a new
    map is drawn)."""
    g = local_map.geometry
    free = planner_grid(local_map, planner, robot).free_mask()
    rng = np.random.default_rng(seed)
    cells = np.argwhere(free)
    if len(cells) < 2:
        return None
    reach_m = g.width * g.resolution_m / 2 - planner.frontier_band_m
    xs, ys = g.cell_centres()
    for _ in range(50):
        a, b = g.cell_to_world(cells[rng.choice(len(cells), 2, replace=False)])
        distance = np.hypot(*(a - b))
        if distance < 3.0:
            continue
        reachable = free
        if planner.frontier_rule == "circle":
            if distance > reach_m:
                continue
            reachable = free & (np.hypot(xs - a[0], ys - a[1]) <= reach_m)
        path, length = shortest_grid_path(reachable, g, tuple(a), tuple(b))
        if math.isfinite(length):
            return a, b, length
    return None


class NaiveRRTStar:
    """The straightforward RRT*: lists, linear nearest search, per-sample footprint loops."""

    def __init__(self, local_map: LocalMap, planner: PlannerConfig, robot: RobotProfile) -> None:
        self.tau = local_map["traversability"].tolist()
        self.g = local_map.geometry
        self.p = planner
        self.k = robot.planner_footprint_cells

    def n_coll(self, x: float, y: float) -> tuple[int, bool]:
        g = self.g
        c = int(math.floor((x - g.origin_xy[0]) / g.resolution_m + 0.5))
        r = int(math.floor((y - g.origin_xy[1]) / g.resolution_m + 0.5))
        lo = self.k // 2
        count, outside = 0, False
        for i in range(r - lo, r - lo + self.k):
            for j in range(c - lo, c - lo + self.k):
                if 0 <= i < g.height and 0 <= j < g.width:
                    count += self.tau[i][j] > self.p.tau_crit
                else:
                    outside = True
        return count, outside

    def segment(self, a, b) -> tuple[int, bool]:
        d = math.dist(a, b)
        s = max(int(math.ceil(d / (0.999 * self.g.resolution_m))), 1)
        worst, outside = 0, False
        for i in range(s + 1):
            t = i / s
            n, o = self.n_coll(a[0] + (b[0] - a[0]) * t, a[1] + (b[1] - a[1]) * t)
            worst, outside = max(worst, n), o
        return worst, outside

    def run(self, start, goal, iterations: int, seed: int) -> int:
        rng = np.random.default_rng(seed)
        xmin, xmax, ymin, ymax = self.g.extent_m
        nodes, parent, cost, frontier = [tuple(start)], [-1], [0.0], [False]
        edges = []
        for _ in range(iterations):
            if rng.random() < self.p.goal_bias:
                s = tuple(goal)
            else:
                s = (xmin + rng.random() * (xmax - xmin), ymin + rng.random() * (ymax - ymin))
            best, bd = -1, math.inf
            for i, q in enumerate(nodes):
                if not frontier[i] and math.dist(q, s) < bd:
                    best, bd = i, math.dist(q, s)
            if bd < 1e-9:
                continue
            q = nodes[best]
            f = min(1.0, self.p.step_m / bd)
            new = (q[0] + (s[0] - q[0]) * f, q[1] + (s[1] - q[1]) * f)
            worst, outside = self.segment(q, new)
            if worst > self.p.coll_max:
                edges.append(new)
                continue
            if worst > 0:
                continue
            n = len(nodes)
            r = min(self.p.near_radius_m, 13.8 * math.sqrt(math.log(n + 1) / (n + 1)))
            near = [i for i, v in enumerate(nodes) if math.dist(v, new) <= r or i == best]
            ok = {i: self.segment(nodes[i], new)[0] == 0 for i in near}
            cands = [
                (cost[i] + math.dist(nodes[i], new), i) for i in near if ok[i] and not frontier[i]
            ]
            c_new, p_new = min(cands)
            nodes.append(new)
            parent.append(p_new)
            cost.append(c_new)
            frontier.append(outside)
            if outside:
                continue
            for i in near:
                c = c_new + math.dist(nodes[i], new)
                if ok[i] and c < cost[i] - 1e-12:
                    parent[i], cost[i] = n, c  # (subtree costs left stale: a lower bound on work)
        return len(nodes)


def path_length(waypoints: np.ndarray) -> float:
    return float(np.hypot(*np.diff(waypoints[:, :2], axis=0).T).sum())


def bench_speed(repeats: int) -> list[list]:
    """Per map size: ms per 1,000 iterations (median, min, max), it/s, the naive RRT*'s it/s and
    the speed-up."""
    return [speed_row(cells, repeats) for cells in (50, 100)]


def speed_row(cells: int, repeats: int) -> list:
    """``bench_speed``'s row for a map of ``cells`` x ``cells``."""
    robot = RobotProfile()
    planner = PlannerConfig(iterations=1000)
    m, start, goal = speed_map(cells, planner, robot)
    fast = common.time_each(
        lambda r: plan_path(m, tuple(goal), planner, robot, start_xy=tuple(start), seed=r),
        range(repeats),
    )
    naive = common.time_each(
        lambda r: NaiveRRTStar(m, planner, robot).run(start, goal, planner.iterations, seed=r),
        range(max(repeats // 2, 1)),
    )
    fast_ips = planner.iterations / fast.median_s
    naive_ips = planner.iterations / naive.median_s
    ms = [round(1e3 * t, 1) for t in (fast.median_s, fast.min_s, fast.max_s)]
    speedup = round(fast_ips / naive_ips, 1)
    return [f"{cells} x {cells}", *ms, round(fast_ips), round(naive_ips), speedup]


def speed_map(cells: int, planner: PlannerConfig, robot: RobotProfile):
    """The speed benchmark's map of ``cells`` x ``cells`` and its query (start, goal)."""
    m, seed = random_map(cells, 7), 7
    q = query(m, planner, robot, seed)
    while q is None:
        seed += 1
        m = random_map(cells, seed)
        q = query(m, planner, robot, seed)
    return m, q[0], q[1]


def bench_against(path: str, repeats: int, frontier_rule: str = "circle") -> list[dict]:
    """Iterations per second of this tree's ``plan_path`` and of the one in ``path``,
    interleaved run by run; in how many runs both grew the same tree (same parents, nodes to
    1e-12 m; a tie between two equally cheap parents can fall either way with the last bit of a
    distance) and found a path of the same cost (to 1e-9)."""
    spec = importlib.util.spec_from_file_location("rrt_star_other", path)
    other = importlib.util.module_from_spec(spec)
    sys.modules["rrt_star_other"] = other
    spec.loader.exec_module(other)
    robot = RobotProfile()
    rows = []
    for cells in (50, 100):
        for tau_weight in (0.0, 2.0):
            planner = PlannerConfig(
                iterations=1000, traversability_cost=tau_weight, frontier_rule=frontier_rule
            )
            m, start, goal = speed_map(cells, planner, robot)
            times: dict[str, list[float]] = {"this": [], "other": []}
            same, same_cost = 0, 0
            for r in range(repeats):
                plans = {}
                for name, fn in (("other", other.plan_path), ("this", plan_path)):
                    with common.Stopwatch() as watch:
                        plans[name] = fn(
                            m, tuple(goal), planner, robot, start_xy=tuple(start), seed=r
                        )
                    times[name].append(watch.s)
                a, b = plans["this"], plans["other"]
                same += bool(
                    a.tree_size == b.tree_size
                    and np.array_equal(a.parents, b.parents)
                    and np.allclose(a.nodes, b.nodes, atol=1e-12)
                )
                same_cost += bool(math.isclose(a.cost, b.cost, rel_tol=1e-9))
            ips = {k: planner.iterations / statistics.median(v) for k, v in times.items()}
            rows.append(
                [
                    f"{cells} x {cells}",
                    tau_weight,
                    round(ips["this"]),
                    round(ips["other"]),
                    round(ips["this"] / ips["other"], 2),
                    f"{same}/{repeats}",
                    f"{same_cost}/{repeats}",
                ]
            )
    return rows


def bench_quality(maps: int, iterations: int, shortcut: bool) -> tuple[list[float], Counter]:
    """Path length over the grid search's on ``maps`` random maps (inf where the goal was
    missed), and the plans' outcomes (goal, sub-goal, no traversable path)."""
    robot = RobotProfile()
    planner = PlannerConfig(iterations=iterations, shortcut=shortcut)
    ratios, seed, outcomes = [], 100, Counter()
    while len(ratios) < maps:
        seed += 1
        m = random_map(50, seed)
        q = query(m, planner, robot, seed)
        if q is None:
            continue
        start, goal, grid_length = q
        result = plan_path(m, tuple(goal), planner, robot, start_xy=tuple(start), seed=seed)
        outcomes[result.status] += 1
        if not result.goal_reached:
            ratios.append(math.inf)  # counted: a failure is a bad path
            continue
        ratios.append(path_length(result.waypoints) / grid_length)
    return ratios, outcomes


def main() -> None:
    parser = common.parser(__doc__)
    parser.add_argument("--quick", action="store_true", help="few repeats and maps")
    parser.add_argument("--against", metavar="FILE", help="another rrt_star.py to time against")
    parser.add_argument(
        "--frontier-rule",
        choices=("circle", "square"),
        default="circle",
        help="this tree's frontier rule with --against (square: the paper's literal rule)",
    )
    args, record = common.start(__file__, __doc__, parser)
    repeats, maps = (3, 5) if args.quick else (9, 20)
    if args.against:
        record.table(
            f"RRT* speed, this tree against {args.against} (1,000 iterations, median of runs)",
            ["map", "tau weight", "this it/s", "other it/s", "ratio", "same tree", "same cost"],
            bench_against(args.against, 3 * repeats, args.frontier_rule),
        )
        record.write()
        return
    record.table(
        f"RRT* speed (1,000 iterations, 3 x 3 footprint, {repeats} runs)",
        ["map", "ms/1000 it median", "min", "max", "it/s", "naive it/s", "speed-up"],
        bench_speed(repeats),
    )
    base = PlannerConfig()
    rows = []
    for iterations, shortcut in ((base.iterations, True), (base.iterations, False), (3000, False)):
        ratios, outcomes = bench_quality(maps, iterations, shortcut)
        finite = [r for r in ratios if math.isfinite(r)]
        rows.append(
            [
                iterations,
                "on" if shortcut else "off",
                round(statistics.median(ratios), 3),
                round(max(finite), 3) if finite else None,
                outcomes["goal"],
                outcomes["subgoal"],
                outcomes["no traversable path"],
            ]
        )
    record.table(
        f"Path quality: RRT* length / grid-search length, {maps} random 50 x 50 maps",
        ["iterations", "shortcut", "median", "max", "goal", "sub-goal", "no path"],
        rows,
    )
    record.write()


if __name__ == "__main__":
    main()
