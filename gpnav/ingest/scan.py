"""The one scan type every reader yields."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def finite_rows(points: np.ndarray) -> np.ndarray:
    """The rows of ``points`` (n, k) whose values are all finite: the array itself when every
    value is (the usual case: one pass, no copy), else a copy without the others."""
    if np.isfinite(points).all():
        return points
    return points[np.isfinite(points).all(axis=1)]


@dataclass
class Scan:
    """One LiDAR sweep.

    ``points`` is (N, 3) float64 in the sensor frame, metres, all finite. ``stamp_ns`` is the
    acquisition time in nanoseconds. Attitude (``roll``, ``pitch``, ``yaw`` in rad) and
    ``position`` (3,) in the fixed frame are ``None`` when the source does not know them.
    ``index`` is the frame's position in its input (0-based), ``source`` what it came from.
    """

    points: np.ndarray
    stamp_ns: int
    frame_id: str = ""
    roll: float | None = None
    pitch: float | None = None
    yaw: float | None = None
    position: np.ndarray | None = None
    index: int = 0
    source: str = ""

    @property
    def has_attitude(self) -> bool:
        return self.roll is not None and self.pitch is not None

    @property
    def pose(self) -> np.ndarray | None:
        """(x, y, z, roll, pitch, yaw) when position and full attitude are known, else None."""
        if self.position is None or not self.has_attitude or self.yaw is None:
            return None
        return np.array([*np.asarray(self.position, float)[:3], self.roll, self.pitch, self.yaw])
