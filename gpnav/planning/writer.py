"""Writes a plan: ``plan.json`` (waypoints in the goal's frame, nodes, status, configuration,
gpnav version) and ``plan.png`` (the planning figure), both atomically."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from gpnav import __version__
from gpnav.atomic import write_json
from gpnav.errors import InputError
from gpnav.grid import map_to_world_xy, world_to_map_xy
from gpnav.mapping.local_map import LocalMap
from gpnav.planning.rrt_star import PlanResult


def _world_pose(local_map: LocalMap, frame: str) -> np.ndarray | None:
    """The map's pose when ``frame`` is "world", None for "map"; InputError otherwise."""
    if frame == "map":
        return None
    if frame != "world":
        raise InputError(f"frame must be 'world' or 'map', got {frame!r}")
    if local_map.pose is None:
        raise InputError("the map carries no pose, so the world frame is unknown; use frame 'map'")
    return np.asarray(local_map.pose, dtype=float)


def map_points_to_frame(points: np.ndarray, local_map: LocalMap, frame: str) -> np.ndarray:
    """(N, 3) map-frame points in ``frame``: "map" as is, "world" turned by the map's pose and
    raised by its z."""
    points = np.asarray(points, dtype=float).reshape(-1, 3)
    pose = _world_pose(local_map, frame)
    if pose is None:
        return points
    xy = map_to_world_xy(points[:, :2], pose)
    return np.column_stack([xy, points[:, 2] + pose[2]])


def goal_to_map(goal_xy: tuple[float, float], local_map: LocalMap, frame: str) -> np.ndarray:
    """The goal (x, y) given in ``frame`` as map-frame (x, y)."""
    goal = np.asarray(goal_xy, dtype=float)
    pose = _world_pose(local_map, frame)
    return goal if pose is None else world_to_map_xy(goal, pose)


def _finite_or_none(value: float) -> float | None:
    return float(value) if math.isfinite(value) else None


def plan_document(
    result: PlanResult,
    local_map: LocalMap,
    goal_xy: tuple[float, float],
    frame: str = "world",
    config: dict[str, Any] | None = None,
    source: str | None = None,
) -> dict[str, Any]:
    """The content of ``plan.json``: every point in ``frame`` (the goal's frame)."""

    def conv(points: np.ndarray) -> list[list[float]]:
        return map_points_to_frame(points, local_map, frame).tolist()

    return {
        "status": result.status,
        "goal_reached": result.goal_reached,
        "frame": frame,
        "goal": [float(v) for v in goal_xy],
        "waypoints": conv(result.waypoints),
        "subgoal": None if result.subgoal is None else conv(result.subgoal)[0],
        "frontier_nodes": conv(result.frontier_nodes),
        "edge_nodes": conv(result.edge_nodes),
        "iterations": result.iterations,
        "tree_size": result.tree_size,
        "cost": _finite_or_none(result.cost),
        "max_traversability": _finite_or_none(result.max_traversability),
        "time_s": result.time_s,
        "seed": result.seed,
        "map_frame_index": local_map.frame_index,
        "map_pose": None if local_map.pose is None else np.asarray(local_map.pose).tolist(),
        "source": source,
        "config": config or {},
        "gpnav_version": __version__,
    }


def write_plan(
    out_dir: str | Path,
    result: PlanResult,
    local_map: LocalMap,
    goal_xy: tuple[float, float],
    frame: str = "world",
    config: dict[str, Any] | None = None,
    source: str | None = None,
) -> Path:
    """Write ``out_dir/plan.json`` and ``out_dir/plan.png``; ``goal_xy`` is in ``frame``.
    Returns the JSON's path."""
    out_dir = Path(out_dir)
    from gpnav.reporting.plan_figure import write_plan_figure

    doc = plan_document(result, local_map, goal_xy, frame, config, source)
    goal_map = goal_to_map(goal_xy, local_map, frame)
    write_plan_figure(out_dir / "plan.png", local_map, result, tuple(goal_map))
    write_json(out_dir / "plan.json", doc)
    return out_dir / "plan.json"
