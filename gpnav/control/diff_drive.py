"""The paper's differential-drive waypoint controller: a polar go-to-goal law.

For a waypoint at distance ``rho`` and bearing ``alpha`` from the robot's heading, and ``beta`` the
angle from the line of sight to the desired heading at the waypoint (the direction of the path's
next segment, or of its last one):

    v = k_rho * rho,    w = k_alpha * alpha + k_beta * beta

(stable for k_rho > 0, k_beta < 0, k_alpha > k_rho), saturated at ``max_speed_mps`` and
``max_turn_radps``. The linear speed is also scaled by ``max(cos(alpha), 0)`` so the robot turns
towards a waypoint behind it instead of driving a wide loop (an addition to the paper's law).
Pure numpy; the follower moves on to the next waypoint within ``waypoint_tolerance_m``.
"""

from __future__ import annotations

import numpy as np

from gpnav.config import ControllerConfig


def wrap_angle(a: float | np.ndarray) -> float | np.ndarray:
    """Angle(s) wrapped into [-pi, pi)."""
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


def polar_command(
    pose_xy_yaw: np.ndarray, target_xy: np.ndarray, heading_rad: float, cfg: ControllerConfig
) -> tuple[float, float]:
    """(v m/s, w rad/s) towards ``target_xy`` for a robot at (x, y, yaw); see the module doc."""
    dx = float(target_xy[0] - pose_xy_yaw[0])
    dy = float(target_xy[1] - pose_xy_yaw[1])
    rho = float(np.hypot(dx, dy))
    bearing = float(np.arctan2(dy, dx))
    alpha = float(wrap_angle(bearing - pose_xy_yaw[2]))
    beta = float(wrap_angle(heading_rad - bearing))
    v = cfg.k_rho * rho * max(np.cos(alpha), 0.0)
    w = cfg.k_alpha * alpha + cfg.k_beta * beta
    v = float(np.clip(v, 0.0, cfg.max_speed_mps))
    w = float(np.clip(w, -cfg.max_turn_radps, cfg.max_turn_radps))
    return v, w


class WaypointFollower:
    """Follows a polyline of waypoints (K x 2 or K x 3, fixed frame) with ``polar_command``."""

    def __init__(self, cfg: ControllerConfig | None = None) -> None:
        self.cfg = cfg or ControllerConfig()
        self.waypoints = np.zeros((0, 2))
        self.index = 0

    def set_path(self, waypoints: np.ndarray) -> None:
        """Follow ``waypoints`` from the first one not already within tolerance."""
        self.waypoints = np.asarray(waypoints, dtype=np.float64)[:, :2].copy()
        self.index = 0

    @property
    def done(self) -> bool:
        """True when every waypoint has been reached (or there is no path)."""
        return self.index >= len(self.waypoints)

    @property
    def end_xy(self) -> np.ndarray | None:
        """The path's last waypoint, or None without a path."""
        return self.waypoints[-1] if len(self.waypoints) else None

    def command(self, pose_xy_yaw: np.ndarray) -> tuple[float, float]:
        """(v, w) for the pose; skips waypoints within tolerance; (0, 0) when done."""
        tol = self.cfg.waypoint_tolerance_m
        while not self.done:
            d = np.hypot(*(self.waypoints[self.index] - pose_xy_yaw[:2]))
            if d > tol:
                break
            self.index += 1
        if self.done:
            return 0.0, 0.0
        k = self.index
        if k + 1 < len(self.waypoints):
            seg = self.waypoints[k + 1] - self.waypoints[k]
        elif k > 0:
            seg = self.waypoints[k] - self.waypoints[k - 1]
        else:
            seg = self.waypoints[k] - pose_xy_yaw[:2]
        heading = float(np.arctan2(seg[1], seg[0]))
        return polar_command(pose_xy_yaw, self.waypoints[k], heading, self.cfg)
