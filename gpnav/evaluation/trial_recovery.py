"""The back-up of a closed-loop trial: with no path left, the robot reverses before it plans again.

A robot whose own cell the map deems untraversable never gets a path where it stands, and an edge
it stands at is in its blind disc: after a failed plan, with no path left, it backs up for
``recovery_reverse_s`` at ``recovery_speed_mps`` and plans no sooner. A method that looks (gp-rrt)
backs up only over ground it has driven (every point of the stretch behind it within
``RETRACE_TOLERANCE_M`` of its own estimated track): reversing is blind. The baselines back up as
before (restricted, grid-rrt often ended no_path on T4).
"""

from __future__ import annotations

import math

import numpy as np

from gpnav.config import TrialConfig

RETRACE_TOLERANCE_M = 0.3  # a back-up keeps this close to the robot's own track


def retraces(
    track_xy: np.ndarray, pose_xy_yaw: np.ndarray, length_m: float, tolerance_m: float
) -> bool:
    """Whether backing up ``length_m`` straight from ``pose_xy_yaw`` (x, y in m, yaw in rad)
    keeps every 0.1 m of the way within ``tolerance_m`` of a point of ``track_xy`` (n, 2): the
    robot then reverses over ground it has driven (a no-length back-up always does)."""
    track = np.asarray(track_xy, dtype=np.float64).reshape(-1, 2)
    steps = int(np.ceil(max(length_m, 0.0) / 0.1))
    if steps == 0:
        return True
    if len(track) == 0:
        return False
    x, y, yaw = (float(v) for v in pose_xy_yaw)
    s = np.linspace(0.0, length_m, steps + 1)[1:, None]
    behind = np.array([x, y]) - s * np.array([math.cos(yaw), math.sin(yaw)])
    gaps = np.hypot(*(behind[:, None, :] - track[None, :, :]).transpose(2, 0, 1)).min(axis=1)
    return bool(np.all(gaps <= tolerance_m))


class BackUp:
    """When the robot reverses: from ``start`` for ``recovery_reverse_s`` of simulated time."""

    def __init__(self, tc: TrialConfig) -> None:
        self.tc = tc
        self.until = -math.inf

    def active(self, now: float) -> bool:
        """Backing up at ``now``."""
        return now < self.until

    def over(self, now: float) -> bool:
        """Not (or no longer) backing up at ``now``."""
        return now >= self.until

    def allowed(self, looks: bool, trajectory: dict[str, list[float]], est: np.ndarray) -> bool:
        """A method that looks (``looks``: it maps the drops and unseen ground it must not drive
        into) backs up only over ground it has driven (its estimated track in ``trajectory``);
        the baselines back up as they always did."""
        if not looks:
            return True
        tc = self.tc
        track = np.column_stack([trajectory["est_x"], trajectory["est_y"]])
        length = tc.recovery_speed_mps * tc.recovery_reverse_s
        return retraces(track, est[[0, 1, 5]], length, RETRACE_TOLERANCE_M)

    def start(self, now: float) -> None:
        self.until = now + self.tc.recovery_reverse_s

    def command(self) -> tuple[float, float]:
        """(v, w) while backing up: straight back at ``recovery_speed_mps``."""
        return -self.tc.recovery_speed_mps, 0.0
