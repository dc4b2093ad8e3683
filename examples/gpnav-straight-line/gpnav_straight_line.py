"""An example gpnav method: drive the straight line to the goal, whatever the scan shows.

gpnav finds it through the entry point ``straight-line`` of the group ``gpnav.methods`` (see
pyproject.toml): ``gpnav trial --method straight-line``, or ``methods: [straight-line]`` in a
sweep file. It is the floor a planner should beat: it never looks at the terrain.
"""

from __future__ import annotations

import time

import numpy as np

from gpnav.config import GpnavConfig
from gpnav.evaluation.methods import MethodContext, MethodStep, path_plan
from gpnav.ingest.scan import Scan
from gpnav.planning.paths import densify


class StraightLine:
    """The straight line to the goal, blind to the terrain (an example plug-in)."""

    name = "straight-line"

    def __init__(self, cfg: GpnavConfig, context: MethodContext) -> None:
        self.step_m = cfg.planner.step_m  # waypoints as far apart as the planner's steps

    def step(self, scan: Scan, goal_xy_map: tuple[float, float], seed: int) -> MethodStep:
        """From the robot (the map frame's origin) to the goal, flat (z 0 in the map frame)."""
        t0 = time.perf_counter()
        line = densify(np.array([[0.0, 0.0], goal_xy_map]), self.step_m)
        waypoints = np.column_stack([line, np.zeros(len(line))])
        length = float(np.hypot(*goal_xy_map))
        plan = path_plan(waypoints, goal_reached=True, cost=length, t0=t0, seed=seed)
        return MethodStep(None, plan, map_time_s=0.0, plan_time_s=time.perf_counter() - t0)
