"""A short memory of recent scans that fills what the current scan cannot see.

A VLP-16 mounted 0.6-0.8 m up sees no ground within 2-3 m of the robot (its lowest beam points
15 deg down). On its own, a single scan therefore leaves the robot standing in a disc of high
GP uncertainty, which the uncertainty mask turns untraversable. When poses are known, the levelled
points of the last few scans, moved into the current levelled frame, are added in the cells the
current scan leaves empty; where the current scan has points it alone is used. The negative
obstacles of the last ``DROP_SCANS`` frames are remembered too (a pit that has come into the
blind disc stays a pit until a scan sees its cells).
"""

from __future__ import annotations

from collections import deque

import numpy as np

from gpnav.grid import GridGeometry, yaw_rotation

DROP_SCANS = 12  # frames whose negative obstacles are remembered


class PointMemory:
    """The levelled points of the last ``scans`` frames, kept in the fixed frame."""

    def __init__(self, scans: int) -> None:
        self._frames: deque[np.ndarray] = deque(maxlen=max(int(scans), 0))
        self._origins: deque[np.ndarray] = deque(maxlen=max(int(scans), 0))  # sensor x, y
        # negative obstacles are kept longer: a pit seen 5 m ahead is in the blind disc scans later
        self._drops: deque[np.ndarray] = deque(maxlen=DROP_SCANS if scans > 0 else 0)

    @property
    def drop_scans(self) -> int:
        """How many frames' negative obstacles are remembered."""
        return self._drops.maxlen or 0

    def __len__(self) -> int:
        return len(self._frames)

    def clear(self) -> None:
        self._frames.clear()
        self._origins.clear()
        self._drops.clear()

    def viewed(
        self, pose: np.ndarray, geometry: GridGeometry, inner_m: float, outer_m: float
    ) -> np.ndarray:
        """H x W bool: cells of this frame between ``inner_m`` and ``outer_m`` (horizontal) from
        the sensor of a remembered scan: ground its beams would have met, had it been there."""
        mask = np.zeros(geometry.shape, dtype=bool)
        if not self._origins:
            return mask
        rotation = yaw_rotation(float(pose[5]))[:2, :2]
        origins = (np.asarray(self._origins) - np.asarray(pose[:2], float)) @ rotation
        xs, ys = geometry.cell_centres()
        for ox, oy in origins:  # a few remembered scans
            r = np.hypot(xs - ox, ys - oy)
            mask |= (r >= inner_m) & (r <= outer_m)
        return mask

    def remember_drops(self, drops: np.ndarray, pose: np.ndarray, geometry: GridGeometry) -> None:
        """Keep the centres of the negative-obstacle cells (H x W bool) of this frame, in the
        fixed frame: a pit that has come into the blind disc stays a pit."""
        if self._drops.maxlen == 0:
            return
        xs, ys = geometry.cell_centres()
        centres = np.stack([xs[drops], ys[drops]], axis=1)
        rotation = yaw_rotation(float(pose[5]))[:2, :2]
        self._drops.append(centres @ rotation.T + np.asarray(pose[:2], dtype=np.float64))

    def recall_drops(self, pose: np.ndarray, geometry: GridGeometry) -> np.ndarray:
        """H x W bool: cells of this frame that the last frames called negative obstacles."""
        mask = np.zeros(geometry.shape, dtype=bool)
        if not self._drops:
            return mask
        rotation = yaw_rotation(float(pose[5]))[:2, :2]
        past = (np.concatenate(list(self._drops)) - np.asarray(pose[:2], float)) @ rotation
        past = past[geometry.contains(past)]
        rc = geometry.world_to_cell(past)
        mask[rc[:, 0], rc[:, 1]] = True
        return mask

    def add(self, points: np.ndarray, pose: np.ndarray) -> None:
        """Remember the levelled points (n, 3) of a scan at ``pose`` (``merge`` does, after using
        the memory; a scan that makes no map is only remembered)."""
        if self._frames.maxlen == 0:
            return
        rotation = yaw_rotation(float(pose[5]))
        position = np.asarray(pose[:3], dtype=np.float64)
        self._frames.append(points @ rotation.T + position)
        self._origins.append(position[:2].copy())

    def merge(self, points: np.ndarray, pose: np.ndarray, geometry: GridGeometry) -> np.ndarray:
        """Levelled points (n, 3) of the current scan plus remembered points in its empty cells.

        ``pose`` is the sensor's (x, y, z, roll, pitch, yaw); the levelled frame is the fixed
        frame turned by yaw about the sensor. The current points are remembered afterwards.
        """
        if self._frames.maxlen == 0:
            return points
        rotation = yaw_rotation(float(pose[5]))
        position = np.asarray(pose[:3], dtype=np.float64)
        merged = points
        if self._frames:
            past = (np.concatenate(list(self._frames)) - position) @ rotation  # R^T (p - t)
            past = past[geometry.contains(past[:, :2])]
            current = points[geometry.contains(points[:, :2])]
            seen = np.zeros(geometry.shape, dtype=bool)
            rc = geometry.world_to_cell(current[:, :2])
            seen[rc[:, 0], rc[:, 1]] = True
            rc = geometry.world_to_cell(past[:, :2])
            fill = past[~seen[rc[:, 0], rc[:, 1]]]
            merged = np.concatenate([points, fill]) if len(fill) else points
        self.add(points, pose)
        return merged
