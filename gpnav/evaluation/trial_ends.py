"""The end rules of a closed-loop trial: each a test of the robot's state in one control period.

``EndRules.reason`` asks them in this order, each period before anything else happens: the goal
within ``goal_tolerance_m`` (true position; "goal"), the robot's own estimate at the goal (within
the controller's waypoint tolerance, where it would stop) while it truly is not ("localization"),
the base within half a robot width of the terrain's border ("off_terrain"), |roll| or |pitch|
beyond ``tip_angle_rad`` or upside down ("tipped"), ``timeout_s`` ("timeout"), less than
``stuck_distance_m`` moved in ``stuck_window_s`` ("stuck"). After a plan, ``max_failed_plans``
plans in a row without a path end it too ("no_path", ``EndRules.after_plan``).
"""

from __future__ import annotations

import bisect
import math

import numpy as np

from gpnav.config import GpnavConfig
from gpnav.simulation.terrain import Terrain

END_REASONS = ("goal", "localization", "off_terrain", "tipped", "stuck", "no_path", "timeout")


def at_goal(pose: np.ndarray, goal: np.ndarray, tolerance_m: float) -> bool:
    """The true position within ``tolerance_m`` of the goal."""
    return math.hypot(*(pose[:2] - goal)) <= tolerance_m


def believes_at_goal(est: np.ndarray, goal: np.ndarray, waypoint_tolerance_m: float) -> bool:
    """The estimate within the controller's waypoint tolerance of the goal: the robot stops where
    it believes the goal is (had it truly come within the goal tolerance, ``at_goal`` held)."""
    return math.hypot(*(est[:2] - goal)) <= waypoint_tolerance_m


def off_terrain(pose: np.ndarray, inner: tuple[float, float, float, float]) -> bool:
    """The base outside ``inner`` (x0, x1, y0, y1): its wheels would leave the heightfield."""
    x0, x1, y0, y1 = inner
    return not (x0 <= pose[0] <= x1 and y0 <= pose[1] <= y1)


def tipped(pose: np.ndarray, rot: np.ndarray, tip_angle_rad: float) -> bool:
    """|roll| or |pitch| (pose[3], pose[4]) beyond ``tip_angle_rad``, or the base upside down."""
    return max(abs(pose[3]), abs(pose[4])) > tip_angle_rad or not rot[2, 2] > 0.0


def timed_out(now: float, timeout_s: float) -> bool:
    return now >= timeout_s


def stuck(
    now: float,
    pose: np.ndarray,
    trajectory: dict[str, list[float]],
    window_s: float,
    distance_m: float,
) -> bool:
    """Less than ``distance_m`` from where the logged ``trajectory`` was ``window_s`` ago (never
    within the first ``window_s``)."""
    if now >= window_s:
        back = bisect.bisect_left(trajectory["t"], now - window_s)
        past = np.array([trajectory["x"][back], trajectory["y"][back]])
        if math.hypot(*(pose[:2] - past)) < distance_m:
            return True
    return False


class EndRules:
    """The fixed parameters of one trial's end rules (see the module docstring)."""

    def __init__(self, terrain: Terrain, goal: np.ndarray, cfg: GpnavConfig) -> None:
        self.goal, self.tc = goal, cfg.trial
        self.waypoint_tolerance_m = cfg.controller.waypoint_tolerance_m
        # Wheels leave the heightfield once the base comes within half a width of its border.
        half = cfg.robot.width_m / 2
        xmin, xmax, ymin, ymax = terrain.bounds_xy
        self.inner = (xmin + half, xmax - half, ymin + half, ymax - half)

    def reason(
        self,
        now: float,
        pose: np.ndarray,
        rot: np.ndarray,
        est: np.ndarray,
        trajectory: dict[str, list[float]],
    ) -> str | None:
        """Why the trial ends now (one of ``END_REASONS``), or None while it goes on."""
        tc = self.tc
        if at_goal(pose, self.goal, tc.goal_tolerance_m):
            return "goal"
        if believes_at_goal(est, self.goal, self.waypoint_tolerance_m):
            return "localization"
        if off_terrain(pose, self.inner):
            return "off_terrain"
        if tipped(pose, rot, tc.tip_angle_rad):
            return "tipped"
        if timed_out(now, tc.timeout_s):
            return "timeout"
        if stuck(now, pose, trajectory, tc.stuck_window_s, tc.stuck_distance_m):
            return "stuck"
        return None

    def after_plan(self, failed_in_row: int) -> str | None:
        """The end "no_path" after ``max_failed_plans`` plans in a row without a path, else None."""
        return "no_path" if failed_in_row >= self.tc.max_failed_plans else None
