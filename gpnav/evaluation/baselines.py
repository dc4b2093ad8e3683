"""The comparison methods of ``gpnav trial --method``: grid-rrt, putn-like and oracle.

Each is driven by the same trial loop, robot, controller, seeds and metrics as ``gp-rrt``:

- ``grid-rrt``: the paper's traversability and RRT* (``plan_path``) on a plain binned elevation
  grid (gpnav.mapping.binned) instead of the GP: what the GP buys, measured.
- ``putn-like``: a re-implementation of the idea of PUTN (Jian et al. 2022), not PUTN itself: a
  global map of what the trial's scans observed, plane-fitting traversability (inclination,
  roughness, sparsity) with gp-rrt's limits (the robot's critical slope, the planner's tau_crit
  and footprint), and a path over the observed cells only (unknown is not traversable) to the
  final goal, or towards it to the edge of the observed map, replanned as the map grows
  (gpnav.mapping.global_map for the map, gpnav.planning.global_plan for the path). At
  the first scan, like grid-rrt, the ground under the robot and
  its blind zone (``baselines.init_radius_m``) is the ground plane the robot stands on, used only
  where no point fell, and gaps between what was observed narrower than ``2 * fill_cells`` (the
  space between LiDAR rings) take the nearest observed height, as in grid-rrt; the edge of the
  observed map does not move. It follows the first ``horizon_m`` of each path and returns it as a
  sub-goal, so the trial replans near its end.
- ``oracle``: the shortest safe path on the ground-truth terrain (gpnav.evaluation.oracle), the
  bound the others are measured against. It ignores the scans.

A method that finds no way returns a plan with status "no traversable path"; the trial counts it
as a failed plan and ends as "no_path" after ``trial.max_failed_plans`` of them, as for gp-rrt.
"""

from __future__ import annotations

import math
import time

import numpy as np

from gpnav.config import GpnavConfig
from gpnav.errors import ConfigError, InputError
from gpnav.evaluation.method_step import MethodContext, MethodStep
from gpnav.grid import GridGeometry, map_to_world_xy, world_to_map_xy, yaw_rotation
from gpnav.ingest.scan import Scan
from gpnav.mapping.local_map import LocalMap
from gpnav.planning.paths import densify
from gpnav.planning.rrt_star import STATUS_GOAL, STATUS_NONE, STATUS_SUBGOAL, PlanResult


def path_plan(
    waypoints_xyz: np.ndarray, goal_reached: bool, cost: float, t0: float, seed: int
) -> PlanResult:
    """A ``PlanResult`` for a path found without a tree (map frame, (K, 3)); empty: no path."""
    wp = np.asarray(waypoints_xyz, dtype=float).reshape(-1, 3)
    status = STATUS_NONE if len(wp) < 2 else STATUS_GOAL if goal_reached else STATUS_SUBGOAL
    empty = np.zeros((0, 3))
    return PlanResult(
        status=status,
        waypoints=wp if len(wp) >= 2 else empty,
        goal_reached=status == STATUS_GOAL,
        subgoal=wp[-1].copy() if status == STATUS_SUBGOAL else None,
        frontier_nodes=empty,
        edge_nodes=empty,
        nodes=empty,
        parents=np.zeros(0, dtype=np.int64),
        iterations=0,
        tree_size=0,
        cost=cost if len(wp) >= 2 else math.inf,
        max_traversability=math.nan,
        time_s=time.perf_counter() - t0,
        seed=int(seed),
    )


def truncate_path(path_xy: np.ndarray, length_m: float) -> tuple[np.ndarray, bool]:
    """The first ``length_m`` of a polyline (K, 2), and whether that is all of it."""
    seg = np.linalg.norm(np.diff(path_xy, axis=0), axis=1)
    along = np.concatenate([[0.0], np.cumsum(seg)])
    if along[-1] <= length_m:
        return path_xy, True
    k = int(np.searchsorted(along, length_m))  # along[k - 1] < length_m <= along[k]
    f = (length_m - along[k - 1]) / max(seg[k - 1], 1e-12)
    cut = path_xy[k - 1] + f * (path_xy[k] - path_xy[k - 1])
    return np.vstack([path_xy[:k], cut]), False


def close_gaps(elevation_m: np.ndarray, max_cells: int) -> np.ndarray:
    """Unknown (NaN) cells in gaps of observed ground narrower than ``2 * max_cells`` cells (a
    binary closing of the observed mask with a disc of radius ``max_cells``) take the height of the
    nearest observed cell; the edge of the observed map does not move outwards."""
    from scipy import ndimage

    z = np.asarray(elevation_m, dtype=np.float64)
    known = np.isfinite(z)
    if max_cells <= 0 or not known.any() or known.all():
        return z.copy()
    r = np.arange(-max_cells, max_cells + 1)
    disc = np.hypot(*np.meshgrid(r, r)) <= max_cells
    pad = max_cells + 1  # closing near the border must not see the outside as observed
    closed = ndimage.binary_closing(np.pad(known, pad), structure=disc)[pad:-pad, pad:-pad]
    _, (ri, ci) = ndimage.distance_transform_edt(~known, return_indices=True)
    return np.where(known, z, np.where(closed, z[ri, ci], np.nan))


class GridRrtMethod:
    """The paper's traversability and RRT* on a binned elevation grid fused over scans."""

    name = "grid-rrt"

    def __init__(self, cfg: GpnavConfig, context: MethodContext | None = None) -> None:
        from gpnav.mapping.binned import BinnedElevationMap
        from gpnav.mapping.pipeline import grid_geometry

        self.cfg = cfg
        self.geometry = grid_geometry(cfg)
        self.model = BinnedElevationMap(cfg)

    def step(self, scan: Scan, goal_xy_map: tuple[float, float], seed: int) -> MethodStep:
        from gpnav.ingest.preprocess import preprocess
        from gpnav.planning.rrt_star import plan_path

        t0 = time.perf_counter()
        try:
            points = preprocess(scan, self.cfg.preprocess, self.cfg.grid)
        except InputError as exc:  # no point left after cropping
            return MethodStep(None, None, time.perf_counter() - t0, 0.0, str(exc))
        t_points = time.perf_counter()
        local_map = self.model.update(scan, points, self.geometry)
        t1 = time.perf_counter()
        local_map.timings_s["preprocess"] = t_points - t0
        local_map.timings_s["total"] = t1 - t0
        plan = plan_path(
            local_map, goal_xy_map, self.cfg.planner, self.cfg.robot, start_xy=(0.0, 0.0), seed=seed
        )
        return MethodStep(local_map, plan, t1 - t0, time.perf_counter() - t1)


def _global_geometry(
    context: MethodContext, resolution_m: float, pose: np.ndarray, goal_xy: np.ndarray
) -> GridGeometry:
    """The terrain's extent when the trial gives it; else a box round robot and goal (+10 m)."""
    if context.terrain is not None:
        xmin, xmax, ymin, ymax = context.terrain.bounds_xy
    else:
        xy = np.stack([pose[:2], goal_xy])
        (xmin, ymin), (xmax, ymax) = xy.min(axis=0) - 10.0, xy.max(axis=0) + 10.0
    shape = (int((ymax - ymin) // resolution_m) + 1, int((xmax - xmin) // resolution_m) + 1)
    return GridGeometry(shape, (float(xmin), float(ymin)), resolution_m)


class PutnLikeMethod:
    """A re-implementation of PUTN's idea (not PUTN): global map, plane fit, global plan."""

    name = "putn-like"

    def __init__(self, cfg: GpnavConfig, context: MethodContext | None = None) -> None:
        self.cfg = cfg
        self.context = context if context is not None else MethodContext()
        self.global_map = None  # GlobalElevationMap, made at the first scan
        self.prior: np.ndarray | None = None  # H x W: the first scan's ground plane, NaN elsewhere

    def _local_map(self, scan: Scan, layers: dict[str, np.ndarray], pose: np.ndarray) -> LocalMap:
        """The global layers sampled on the local grid around the sensor (z relative to it)."""
        from gpnav.mapping.pipeline import grid_geometry

        local = grid_geometry(self.cfg)
        xs, ys = local.cell_centres()
        world = map_to_world_xy(np.stack([xs, ys], axis=-1), pose)
        g = self.global_map.geometry
        inside = g.contains(world)
        rc = np.where(inside[..., None], g.world_to_cell(world), 0)
        out = {}
        for name, layer in layers.items():
            out[name] = np.where(inside, layer[rc[..., 0], rc[..., 1]], np.nan)
        out["elevation"] = out["elevation"] - pose[2]
        out["variance"] = np.where(inside, out["variance"], 1.0)
        out["traversability"] = np.where(
            np.isfinite(out["traversability"]), out["traversability"], 1.0
        )
        return LocalMap.of_scan(
            scan,
            local,
            out,
            pose=pose,
            hyperparameters={"method": "putn-like (re-implementation of the PUTN idea)"},
        )

    def _initial_ground(
        self, scan: Scan, points: np.ndarray, pose: np.ndarray, to_world: np.ndarray
    ) -> np.ndarray:
        """The first scan's ground plane under the robot within ``init_radius_m`` (and its
        footprint) on the global grid, fixed frame; NaN elsewhere."""
        from gpnav.mapping.binned import bin_elevation, ground_height_m, ground_plane_points

        g = self.global_map.geometry
        robot = self.cfg.robot
        step = g.resolution_m / 2
        reach = max(float(self.cfg.baselines.init_radius_m), robot.length_m / 2, robot.width_m / 2)
        axis = np.arange(-reach, reach + 1e-9, step)
        xy = np.stack(np.meshgrid(axis, axis), axis=-1).reshape(-1, 2)
        footprint = (np.abs(xy[:, 0]) <= robot.length_m / 2) & (
            np.abs(xy[:, 1]) <= robot.width_m / 2
        )
        xy = xy[footprint | (np.hypot(xy[:, 0], xy[:, 1]) <= self.cfg.baselines.init_radius_m)]
        ground = ground_height_m(points, -robot.sensor_height_m)
        plane = ground_plane_points(float(scan.roll or 0.0), float(scan.pitch or 0.0), xy, ground)
        prior, _ = bin_elevation(plane @ to_world.T + pose[:3], g, "mean")
        return prior

    def step(self, scan: Scan, goal_xy_map: tuple[float, float], seed: int) -> MethodStep:
        from gpnav.config import to_dict
        from gpnav.ingest.preprocess import preprocess
        from gpnav.mapping.binned import grid_layers
        from gpnav.mapping.global_map import GlobalElevationMap, plane_fit_traversability
        from gpnav.planning.global_plan import plan_global
        from gpnav.traversability.features import nearest_fill

        t0 = time.perf_counter()
        pose = scan.pose
        if pose is None:
            raise ConfigError("putn-like needs scans with a pose (position and attitude)")
        b = self.cfg.baselines
        goal_world = map_to_world_xy(np.asarray(goal_xy_map, float), pose)
        if self.global_map is None:
            geometry = _global_geometry(self.context, b.global_resolution_m, pose, goal_world)
            self.global_map = GlobalElevationMap(geometry, b.statistic)
        try:
            points = preprocess(scan, self.cfg.preprocess, self.cfg.grid)
        except InputError:
            points = np.zeros((0, 3))  # nothing new: plan on the map as it is
        to_world = yaw_rotation(float(pose[5]))
        self.global_map.add_points(points @ to_world.T + pose[:3])
        g = self.global_map.geometry
        if self.prior is None:
            self.prior = self._initial_ground(scan, points, pose, to_world)
        elevation = self.global_map.elevation
        elevation = np.where(np.isfinite(elevation), elevation, self.prior)
        elevation = close_gaps(elevation, int(b.fill_cells))
        fit = plane_fit_traversability(elevation, g.resolution_m, self.cfg.robot, b)
        layers = grid_layers(elevation, g, self.cfg)  # with PUTN's plane fit for flatness and tau
        layers["flatness"] = fit.inclination_rad
        layers["roughness"] = fit.roughness_m
        layers["sparsity"] = fit.sparsity
        layers["traversability"] = fit.traversability
        t1 = time.perf_counter()
        plan = plan_global(
            fit.traversability,
            g,
            (float(pose[0]), float(pose[1])),
            (float(goal_world[0]), float(goal_world[1])),
            self.cfg.planner.tau_crit,
            self.cfg.robot.planner_footprint_cells,
        )
        local_map = self._local_map(scan, layers, pose)
        local_map.config = to_dict(self.cfg)
        if plan is None:
            return MethodStep(
                local_map,
                path_plan(np.zeros((0, 3)), False, math.inf, t1, seed),
                t1 - t0,
                time.perf_counter() - t1,
                "putn-like: no path to the goal on the global map",
            )
        path, whole = truncate_path(plan.path_xy, b.horizon_m)
        path = densify(path, self.cfg.planner.step_m)
        z = nearest_fill(elevation)
        rc = g.world_to_cell(path)
        rc = np.clip(rc, 0, np.array(g.shape) - 1)
        wp = np.column_stack([world_to_map_xy(path, pose), z[rc[:, 0], rc[:, 1]] - pose[2]])
        return MethodStep(
            local_map,
            path_plan(wp, whole and plan.goal_reached, plan.cost, t1, seed),
            t1 - t0,
            time.perf_counter() - t1,
        )


class OracleMethod:
    """The shortest safe path on the ground-truth terrain, driven by the same controller."""

    name = "oracle"

    def __init__(self, cfg: GpnavConfig, context: MethodContext | None = None) -> None:
        context = context if context is not None else MethodContext()
        if context.terrain is None:
            raise ConfigError("the oracle method needs the trial's terrain")
        self.cfg = cfg
        self.terrain = context.terrain

    def step(self, scan: Scan, goal_xy_map: tuple[float, float], seed: int) -> MethodStep:
        from gpnav.evaluation.oracle import oracle_path

        t0 = time.perf_counter()
        pose = scan.pose
        if pose is None:
            raise ConfigError("the oracle method needs scans with a pose")
        goal = map_to_world_xy(np.asarray(goal_xy_map, float), pose)
        found = oracle_path(
            self.terrain,
            (float(pose[0]), float(pose[1])),
            (float(goal[0]), float(goal[1])),
            self.cfg.robot,
        )
        if found is None:
            plan = path_plan(np.zeros((0, 3)), False, math.inf, t0, seed)
            return MethodStep(None, plan, 0.0, time.perf_counter() - t0, "oracle: no safe path")
        path = densify(found.path_xy, self.cfg.planner.step_m)
        z = self.terrain.height(path[:, 0], path[:, 1]) - pose[2]
        wp = np.column_stack([world_to_map_xy(path, pose), z])
        return MethodStep(
            None, path_plan(wp, True, found.length_m, t0, seed), 0.0, time.perf_counter() - t0
        )
