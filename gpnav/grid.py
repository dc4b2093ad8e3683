"""Grid geometry: the one object that travels with every H x W map array.

Row = y, column = x. ``origin_xy`` is the centre of cell (0, 0) in metres, ``resolution_m`` the
cell size. A map centred on the robot has its origin at ``-(W - 1) / 2 * resolution``.

The frames that go with it: rotations (scipy's ``Rotation``, one convention for all of gpnav)
and the planar transforms between the fixed frame and a robot's levelled map frame.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class GridGeometry:
    """Shape, origin and resolution of a regular grid."""

    shape: tuple[int, int]  # (H, W) = (rows along y, columns along x)
    origin_xy: tuple[float, float]  # x, y of the centre of cell (0, 0), m
    resolution_m: float

    @classmethod
    def centred(cls, width_m: float, height_m: float, resolution_m: float) -> GridGeometry:
        """A grid of ``width_m`` x ``height_m`` centred on (0, 0)."""
        w = int(round(width_m / resolution_m))
        h = int(round(height_m / resolution_m))
        return cls((h, w), (-(w - 1) / 2 * resolution_m, -(h - 1) / 2 * resolution_m), resolution_m)

    @property
    def height(self) -> int:
        return self.shape[0]

    @property
    def width(self) -> int:
        return self.shape[1]

    @property
    def extent_m(self) -> tuple[float, float, float, float]:
        """(xmin, xmax, ymin, ymax) of the cell edges, for imshow's ``extent``."""
        r = self.resolution_m
        x0, y0 = self.origin_xy
        return (x0 - r / 2, x0 + (self.width - 0.5) * r, y0 - r / 2, y0 + (self.height - 0.5) * r)

    def cell_centres(self) -> tuple[np.ndarray, np.ndarray]:
        """X and Y of every cell centre, each H x W."""
        xs = self.origin_xy[0] + np.arange(self.width) * self.resolution_m
        ys = self.origin_xy[1] + np.arange(self.height) * self.resolution_m
        return np.meshgrid(xs, ys)

    def world_to_cell(self, xy: np.ndarray) -> np.ndarray:
        """Integer (row, col) of the cells holding points ``xy`` (..., 2); may lie outside."""
        xy = np.asarray(xy, dtype=float)
        col = np.floor((xy[..., 0] - self.origin_xy[0]) / self.resolution_m + 0.5).astype(np.int64)
        row = np.floor((xy[..., 1] - self.origin_xy[1]) / self.resolution_m + 0.5).astype(np.int64)
        return np.stack([row, col], axis=-1)

    def cell_to_world(self, rc: np.ndarray) -> np.ndarray:
        """Centre (x, y) of cells ``rc`` (..., 2) given as (row, col)."""
        rc = np.asarray(rc, dtype=float)
        x = self.origin_xy[0] + rc[..., 1] * self.resolution_m
        y = self.origin_xy[1] + rc[..., 0] * self.resolution_m
        return np.stack([x, y], axis=-1)

    def contains(self, xy: np.ndarray) -> np.ndarray:
        """True where ``xy`` (..., 2) falls inside the grid."""
        rc = self.world_to_cell(xy)
        return (
            (rc[..., 0] >= 0)
            & (rc[..., 0] < self.height)
            & (rc[..., 1] >= 0)
            & (rc[..., 1] < self.width)
        )


def rotation_rpy(roll_rad: float, pitch_rad: float, yaw_rad: float) -> np.ndarray:
    """R = Rz(yaw) Ry(pitch) Rx(roll) (3 x 3): sensor -> fixed frame (ROS convention)."""
    from scipy.spatial.transform import Rotation

    return Rotation.from_euler("xyz", [roll_rad, pitch_rad, yaw_rad]).as_matrix()


def levelling_rotation(roll_rad: float, pitch_rad: float) -> np.ndarray:
    """Ry(pitch) Rx(roll) (3 x 3): sensor frame -> gravity-aligned frame with the sensor's yaw."""
    return rotation_rpy(roll_rad, pitch_rad, 0.0)


def yaw_rotation(yaw_rad: float) -> np.ndarray:
    """The 3 x 3 rotation by ``yaw_rad`` about z: levelled map frame -> fixed frame."""
    return rotation_rpy(0.0, 0.0, yaw_rad)


def world_to_map_xy(xy: np.ndarray, pose: np.ndarray) -> np.ndarray:
    """Fixed-frame (x, y) (..., 2) into the levelled robot (map) frame of ``pose``.

    ``pose`` is (x, y, z, roll, pitch, yaw); the map frame is centred on (x, y) and turned by yaw.
    """
    xy = np.asarray(xy, dtype=float)
    c, s = np.cos(pose[5]), np.sin(pose[5])
    d = xy - np.asarray(pose[:2], dtype=float)
    return np.stack([c * d[..., 0] + s * d[..., 1], -s * d[..., 0] + c * d[..., 1]], axis=-1)


def map_to_world_xy(xy: np.ndarray, pose: np.ndarray) -> np.ndarray:
    """Inverse of ``world_to_map_xy``."""
    xy = np.asarray(xy, dtype=float)
    c, s = np.cos(pose[5]), np.sin(pose[5])
    x = pose[0] + c * xy[..., 0] - s * xy[..., 1]
    y = pose[1] + s * xy[..., 0] + c * xy[..., 1]
    return np.stack([x, y], axis=-1)
