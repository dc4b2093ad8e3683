"""When a closed-loop trial scans: to plan, or to look whether its path is still clear.

Plan when there is no path, when it is used up, or when the robot is within ``replan_distance_m``
of its end and the end is a sub-goal (not the goal). Look (a method with ``look``, gp-rrt: map
the new scan and keep the path while it stays clear) every ``rescan_distance_m`` driven along a
path. Either at most once per ``min_replan_interval_s``, and never while backing up.
"""

from __future__ import annotations

import math

import numpy as np

from gpnav.config import TrialConfig
from gpnav.control.diff_drive import WaypointFollower
from gpnav.evaluation.trial_recovery import BackUp


class ScanSchedule:
    """The last scan's time and place, whether the path ends at the goal, and the rules on them."""

    def __init__(self, tc: TrialConfig) -> None:
        self.tc = tc
        self.last_attempt = -math.inf
        self.scan_xy: np.ndarray | None = None  # estimated position of the last scan
        self.plan_to_goal = False  # the follower's path ends at the goal, not a sub-goal

    def scanned(self, now: float, est: np.ndarray) -> None:
        """Note a scan at ``now`` from the estimated pose ``est``."""
        self.last_attempt = now
        self.scan_xy = est[:2].copy()

    def plan_due(
        self, now: float, est: np.ndarray, follower: WaypointFollower, backup: BackUp
    ) -> bool:
        """No path, its end reached, or near the end of a sub-goal path; not too soon after the
        last attempt, nor while backing up."""
        tc = self.tc
        end = follower.end_xy
        near_end = (
            end is not None
            and not self.plan_to_goal
            and math.hypot(*(est[:2] - end)) <= tc.replan_distance_m
        )
        return (follower.done or near_end) and self.may_scan(now, backup)

    def look_due(
        self,
        now: float,
        est: np.ndarray,
        follower: WaypointFollower,
        can_look: bool,
        backup: BackUp,
    ) -> bool:
        """Following a path, ``rescan_distance_m`` driven since the last scan, with a method
        that can look (keep its path on a new map); not too soon after the last scan."""
        tc = self.tc
        return (
            tc.rescan_distance_m > 0
            and can_look
            and not follower.done
            and self.scan_xy is not None
            and math.hypot(*(est[:2] - self.scan_xy)) >= tc.rescan_distance_m
            and self.may_scan(now, backup)
        )

    def may_scan(self, now: float, backup: BackUp) -> bool:
        """Not too soon after the last scan (``min_replan_interval_s``), nor while backing up."""
        return now - self.last_attempt >= self.tc.min_replan_interval_s and backup.over(now)
