"""Sensor attitude for levelling: where it comes from and how it is matched to each cloud.

A bag may carry the attitude as nav_msgs/Odometry, sensor_msgs/Imu (its orientation, or gravity
from ``linear_acceleration`` when ``orientation_covariance[0] == -1``) or tf/tf_static (the chain
from the fixed frame to the cloud's frame). Each becomes an ``AttitudeTrack``: stamped rotations
(sensor-to-fixed) and, when known, positions, interpolated at the cloud stamps (slerp for the
rotation, linear for the position; the nearest sample outside the track's time span).

Imu and Odometry are taken as the attitude of the LiDAR itself (the usual case of a LiDAR
mounted level on the base or an IMU inside the LiDAR); tf composes the real mounting chain.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

GRAVITY_MPS2 = 9.80665


@dataclass
class AttitudeOptions:
    """Which attitude to use. Unset fields are chosen automatically (see ``open_source``).

    ``source`` is ``"auto"``, ``"imu"``, ``"odometry"``, ``"tf"`` or ``"none"``. Naming a topic or
    ``fixed_frame`` selects that source. ``use_tf`` False skips tf in the automatic choice.
    """

    source: str = "auto"
    imu_topic: str | None = None
    odometry_topic: str | None = None
    fixed_frame: str | None = None
    use_tf: bool = True


@dataclass
class AttitudeTrack:
    """Stamped sensor-to-fixed rotations (``quat_xyzw`` (K, 4)) and optional positions (K, 3).

    ``yaw_known`` is False for gravity-only attitude (roll and pitch from the accelerometer).
    """

    stamps_ns: np.ndarray
    quat_xyzw: np.ndarray
    positions: np.ndarray | None = None
    yaw_known: bool = True
    _slerp: Slerp | None = field(default=None, init=False, repr=False)

    @classmethod
    def from_samples(
        cls,
        stamps_ns: np.ndarray,
        quat_xyzw: np.ndarray,
        positions: np.ndarray | None = None,
        yaw_known: bool = True,
    ) -> AttitudeTrack:
        """Sorted by stamp, duplicate stamps dropped (the first kept), quaternions normalised."""
        stamps = np.asarray(stamps_ns, dtype=np.int64)
        order = np.argsort(stamps, kind="stable")
        stamps = stamps[order]
        keep = np.concatenate([[True], np.diff(stamps) > 0]) if stamps.size else stamps.astype(bool)
        q = np.asarray(quat_xyzw, dtype=np.float64)[order][keep]
        q = q / np.linalg.norm(q, axis=1, keepdims=True)
        pos = None if positions is None else np.asarray(positions, dtype=np.float64)[order][keep]
        return cls(stamps[keep], q, pos, yaw_known)

    def __len__(self) -> int:
        return int(self.stamps_ns.size)

    def at(self, stamps_ns: np.ndarray) -> tuple[Rotation, np.ndarray | None]:
        """Rotations (and positions (M, 3) or None) at ``stamps_ns`` (M,)."""
        t = np.asarray(stamps_ns, dtype=np.int64).reshape(-1)
        if len(self) == 1:
            rot = Rotation.from_quat(np.repeat(self.quat_xyzw, t.size, axis=0))
            pos = None if self.positions is None else np.repeat(self.positions, t.size, axis=0)
            return rot, pos
        # Seconds relative to the first sample keep float64 precision at epoch-scale stamps.
        rel = (self.stamps_ns - self.stamps_ns[0]).astype(np.float64) * 1e-9
        query = np.clip((t - self.stamps_ns[0]).astype(np.float64) * 1e-9, rel[0], rel[-1])
        if self._slerp is None:
            self._slerp = Slerp(rel, Rotation.from_quat(self.quat_xyzw))
        rot = self._slerp(query)
        pos = None
        if self.positions is not None:
            pos = np.stack([np.interp(query, rel, self.positions[:, i]) for i in range(3)], -1)
        return rot, pos


QUATERNION_NORM_TOLERANCE = 0.1


def first_bad_quaternion(quat: np.ndarray) -> int | None:
    """Index of the first quaternion of ``quat`` (K, 4) that is not finite or whose norm is off
    1 by more than ``QUATERNION_NORM_TOLERANCE`` (zero, or not a rotation); None when all are
    good. Such a quaternion would make scipy's ``Rotation`` fail, or normalise to NaN."""
    q = np.asarray(quat, dtype=np.float64).reshape(-1, 4)
    with np.errstate(over="ignore", invalid="ignore"):
        norm = np.linalg.norm(q, axis=1)
    bad = ~(np.isfinite(q).all(axis=1) & (np.abs(norm - 1.0) <= QUATERNION_NORM_TOLERANCE))
    return int(np.argmax(bad)) if bad.any() else None


def quat_from_gravity(accel: np.ndarray) -> np.ndarray:
    """Roll and pitch (yaw 0) from accelerometer readings (K, 3) at rest, as quaternions (K, 4).

    At rest the accelerometer reads the reaction to gravity, ``R^T (0, 0, g)`` in the sensor
    frame, so roll = atan2(a_y, a_z) and pitch = atan2(-a_x, sqrt(a_y^2 + a_z^2)).
    """
    a = np.asarray(accel, dtype=np.float64).reshape(-1, 3)
    roll = np.arctan2(a[:, 1], a[:, 2])
    pitch = np.arctan2(-a[:, 0], np.hypot(a[:, 1], a[:, 2]))
    rpy = np.stack([roll, pitch, np.zeros_like(roll)], axis=-1)
    return Rotation.from_euler("xyz", rpy).as_quat()


def rpy_from_rotation(rot: Rotation) -> np.ndarray:
    """(M, 3) roll, pitch, yaw in rad of R = Rz(yaw) Ry(pitch) Rx(roll)."""
    return np.atleast_2d(rot.as_euler("ZYX"))[:, ::-1].copy()


@dataclass
class TfEdge:
    """Stamped transforms parent -> child: rotation (K, 4) and translation (K, 3) of the child."""

    parent: str
    child: str
    stamps_ns: list[int]
    quat_xyzw: list[np.ndarray]
    translation: list[np.ndarray]
    static: bool

    def track(self) -> AttitudeTrack:
        return AttitudeTrack.from_samples(
            np.asarray(self.stamps_ns), np.asarray(self.quat_xyzw), np.asarray(self.translation)
        )


def chain_to(edges: dict[str, TfEdge], frame: str, fixed_frame: str | None) -> list[TfEdge]:
    """The edges from ``fixed_frame`` (or the tree's root when None) down to ``frame``.

    Returned root first. Raises KeyError naming the problem when there is no such chain.
    """
    chain: list[TfEdge] = []
    node = frame
    seen = {frame}
    while node in edges and node != fixed_frame:
        edge = edges[node]
        chain.append(edge)
        node = edge.parent
        if node in seen:
            raise KeyError(f"tf has a loop through frame {node!r}")
        seen.add(node)
    if fixed_frame is not None and node != fixed_frame:
        raise KeyError(f"tf has no chain from {fixed_frame!r} to {frame!r} (its root is {node!r})")
    if not chain:
        raise KeyError(f"tf has no transform to frame {frame!r}")
    return chain[::-1]


def compose_chain(chain: list[TfEdge]) -> AttitudeTrack:
    """One track of the fixed-frame pose of the chain's last child, sampled at every stamp of
    the chain's moving edges (static edges are constant)."""
    tracks = [e.track() for e in chain]
    moving = [t for t, e in zip(tracks, chain, strict=True) if not e.static]
    stamps = np.unique(np.concatenate([t.stamps_ns for t in (moving or tracks)]))
    rot = Rotation.identity(stamps.size)
    pos = np.zeros((stamps.size, 3))
    for track in tracks:
        r, p = track.at(stamps)
        pos = pos + rot.apply(p)
        rot = rot * r
    return AttitudeTrack(stamps, rot.as_quat(), pos, True)
