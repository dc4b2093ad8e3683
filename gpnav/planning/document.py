"""A plan as a document: the content of ``plan.json`` (waypoints in the goal's frame, nodes, the
tree, status, configuration, gpnav version) made from a ``PlanResult``, and the ``PlanResult``
(map frame) read back from one for figures drawn later; the conversions between the map frame
and the world frame they need. No I/O: the run writers write the documents."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from gpnav import __version__
from gpnav.errors import InputError
from gpnav.grid import map_to_world_xy, world_to_map_xy
from gpnav.mapping.local_map import LocalMap
from gpnav.planning.rrt_star import PlanResult

TREE_DECIMALS = 3  # tree nodes are stored to the millimetre: they are for drawing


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


def frame_points_to_map(points: Any, local_map: LocalMap, frame: str) -> np.ndarray:
    """Inverse of ``map_points_to_frame``: (N, 3) points given in ``frame`` into the map frame."""
    points = np.asarray(points, dtype=float).reshape(-1, 3)
    pose = _world_pose(local_map, frame)
    if pose is None:
        return points
    xy = world_to_map_xy(points[:, :2], pose)
    return np.column_stack([xy, points[:, 2] - pose[2]])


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
    extra: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """The content of ``plan.json``: every point in ``frame`` (the goal's frame); the tree as
    ``tree_nodes`` (N, 3, to the mm) and ``tree_parents`` (N, -1 for the root); ``extra``
    fields are added at the end."""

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
        "tree_nodes": np.round(
            map_points_to_frame(result.nodes, local_map, frame), TREE_DECIMALS
        ).tolist(),
        "tree_parents": np.asarray(result.parents, dtype=int).tolist(),
        "map_frame_index": local_map.frame_index,
        "stamp_ns": int(local_map.stamp_ns),
        "map_pose": None if local_map.pose is None else np.asarray(local_map.pose).tolist(),
        "source": source,
        "config": config or {},
        "gpnav_version": __version__,
        **(extra or {}),
    }


def plan_result_from_document(doc: dict[str, Any], local_map: LocalMap) -> PlanResult:
    """The ``PlanResult`` (map frame) a plan document describes, for drawing it again: the tree
    as stored (to the mm). ``InputError`` when the document is not one."""
    try:
        frame = str(doc["frame"])

        def pts(key: str) -> np.ndarray:
            return frame_points_to_map(doc.get(key) or [], local_map, frame)

        subgoal = doc.get("subgoal")
        cost, max_tau = doc.get("cost"), doc.get("max_traversability")
        return PlanResult(
            status=str(doc["status"]),
            waypoints=pts("waypoints"),
            goal_reached=bool(doc["goal_reached"]),
            subgoal=None if subgoal is None else frame_points_to_map(subgoal, local_map, frame)[0],
            frontier_nodes=pts("frontier_nodes"),
            edge_nodes=pts("edge_nodes"),
            nodes=pts("tree_nodes"),
            parents=np.asarray(doc.get("tree_parents") or [], dtype=np.int64),
            iterations=int(doc["iterations"]),
            tree_size=int(doc["tree_size"]),
            cost=math.inf if cost is None else float(cost),
            max_traversability=math.nan if max_tau is None else float(max_tau),
            time_s=float(doc["time_s"]),
            seed=int(doc["seed"]),
        )
    except (KeyError, TypeError, ValueError) as exc:
        raise InputError(f"not a gpnav plan document ({type(exc).__name__}: {exc})") from exc
