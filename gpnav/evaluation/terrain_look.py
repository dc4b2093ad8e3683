"""A look at a terrain before trials on it (``gpnav info TERRAIN``): its extent, cell size, units
and offset, its slope statistics, the share of ground the robot may stand on (the oracle's
safety test, ``gpnav.evaluation.oracle``), whether a start and a goal stand on safe ground, and
the oracle's path between them."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from gpnav.config import RobotProfile
from gpnav.evaluation.oracle import OraclePath, SafetyMap, safe_path, safety_map
from gpnav.simulation.terrain import Terrain


@dataclass
class TerrainLook:
    """What ``look_at_terrain`` found; ``facts`` is what the CLI prints (and JSON can hold)."""

    facts: dict[str, Any]
    safety: SafetyMap
    path: OraclePath | None


def slope_statistics(terrain: Terrain, slope_crit_rad: float) -> dict[str, float]:
    """Median, 95th percentile and maximum slope (rad) of the raster's cells, and the share of
    cells steeper than ``slope_crit_rad``."""
    gy, gx = np.gradient(terrain.heights, terrain.geometry.resolution_m)
    slope = np.arctan(np.hypot(gx, gy))
    return {
        "median_rad": float(np.median(slope)),
        "p95_rad": float(np.percentile(slope, 95)),
        "max_rad": float(slope.max()),
        "over_crit_share": float((slope > slope_crit_rad).mean()),
    }


def _where(safety: SafetyMap, xy: tuple[float, float]) -> str:
    point = np.asarray(xy, float)
    if not safety.geometry.contains(point):
        return "outside the terrain"
    return "safe" if bool(safety.is_safe_xy(point)) else "unsafe"


def look_at_terrain(
    terrain: Terrain,
    robot: RobotProfile,
    start_xy: tuple[float, float] | None = None,
    goal_xy: tuple[float, float] | None = None,
    resolution_m: float = 0.2,
) -> TerrainLook:
    """The look at ``terrain`` for ``robot`` (module docstring); the oracle's path when both
    ``start_xy`` and ``goal_xy`` are given and stand on safe ground."""
    xmin, xmax, ymin, ymax = terrain.bounds_xy
    z = terrain.heights
    safety = safety_map(terrain, robot, resolution_m)
    facts: dict[str, Any] = {
        "name": terrain.name,
        "source": terrain.source,
        "extent_m": {"x": [xmin, xmax], "y": [ymin, ymax], "z": [float(z.min()), float(z.max())]},
        "size_m": [xmax - xmin, ymax - ymin],
        "cells": list(terrain.geometry.shape),
        "cell_size_m": terrain.geometry.resolution_m,
        "slope": slope_statistics(terrain, robot.slope_crit_rad),
        "safe_share": float(safety.safe.mean()),
        "robot": {"slope_crit_rad": robot.slope_crit_rad, "step_crit_m": robot.step_crit_m},
    }
    path = None
    if start_xy is not None and goal_xy is not None:
        facts["start"] = {"xy": list(start_xy), "ground": _where(safety, start_xy)}
        facts["goal"] = {"xy": list(goal_xy), "ground": _where(safety, goal_xy)}
        if facts["start"]["ground"] == facts["goal"]["ground"] == "safe":
            path = safe_path(safety, terrain, start_xy, goal_xy)
        facts["oracle_length_m"] = None if path is None else path.length_m
        facts["straight_m"] = float(np.hypot(*np.subtract(goal_xy, start_xy)))
    return TerrainLook(facts, safety, path)
