"""Scan files: PCD (through Open3D) and NPZ, one scan per file.

NPZ schema (``numpy.savez``): ``points`` (N, 3) float, metres, sensor frame (required);
optional ``stamp_ns`` (int, ns), ``roll``, ``pitch``, ``yaw`` (float, rad; R = Rz Ry Rx,
sensor-to-fixed), ``position`` (3,) in the fixed frame, ``frame_id`` (str).

PCD carries the attitude in its standard ``VIEWPOINT tx ty tz qw qx qy qz`` header line (the
sensor pose); the identity viewpoint, Open3D's default, means "unknown". PCD files have no stamp.
"""

from __future__ import annotations

import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from gpnav.errors import InputError

NPZ_KEYS = ("points", "stamp_ns", "roll", "pitch", "yaw", "position", "frame_id")


@dataclass
class FileScan:
    """What one scan file holds (attitude and stamp may be unknown)."""

    points: np.ndarray
    stamp_ns: int | None = None
    roll: float | None = None
    pitch: float | None = None
    yaw: float | None = None
    position: np.ndarray | None = None
    frame_id: str = ""


def _finite(points: np.ndarray, path: Path) -> np.ndarray:
    points = np.asarray(points, dtype=np.float64)
    if points.ndim != 2 or points.shape[1] != 3:
        raise InputError(f"points must be (N, 3), got shape {points.shape}", path)
    return points[np.isfinite(points).all(axis=1)]


def _scalar(data: np.lib.npyio.NpzFile, key: str) -> float | None:
    return float(np.asarray(data[key]).reshape(-1)[0]) if key in data.files else None


def npz_stamp_ns(path: Path) -> int | None:
    """The ``stamp_ns`` of an NPZ scan without reading its points, or None."""
    try:
        with np.load(path, allow_pickle=False) as data:
            return int(np.asarray(data["stamp_ns"]).reshape(-1)[0]) if "stamp_ns" in data else None
    except (OSError, ValueError, zipfile.BadZipFile, EOFError) as exc:
        raise InputError(f"cannot read NPZ: {exc}", path) from None


def read_npz(path: Path) -> FileScan:
    """One NPZ scan (see the module docstring for the schema)."""
    try:
        with np.load(path, allow_pickle=False) as data:
            if "points" not in data.files:
                raise InputError(f"NPZ has no 'points' array (has: {data.files})", path)
            position = (
                np.asarray(data["position"], float).reshape(3) if "position" in data else None
            )
            return FileScan(
                points=_finite(data["points"], path),
                stamp_ns=int(np.asarray(data["stamp_ns"]).reshape(-1)[0])
                if "stamp_ns" in data.files
                else None,
                roll=_scalar(data, "roll"),
                pitch=_scalar(data, "pitch"),
                yaw=_scalar(data, "yaw"),
                position=position,
                frame_id=str(data["frame_id"]) if "frame_id" in data.files else "",
            )
    except (OSError, ValueError, zipfile.BadZipFile, EOFError) as exc:
        raise InputError(f"cannot read NPZ: {exc}", path) from None


def _pcd_header(path: Path) -> tuple[np.ndarray | None, int | None, str, int]:
    """From a PCD header: the 7 numbers of VIEWPOINT (or None), POINTS (or None), the DATA kind
    and, for ``ascii``, the number of non-empty data lines (else -1)."""
    viewpoint, points, kind = None, None, ""
    with open(path, "rb") as f:
        for _ in range(32):
            line = f.readline()
            if not line:
                break
            words = line.decode("ascii", "replace").split()
            key = words[0].upper() if words else ""
            if key == "VIEWPOINT" and len(words) == 8:
                try:
                    viewpoint = np.array([float(w) for w in words[1:]])
                except ValueError:
                    viewpoint = None
            elif key == "POINTS" and len(words) == 2 and words[1].isdigit():
                points = int(words[1])
            elif key == "DATA":
                kind = words[1].lower() if len(words) > 1 else ""
                break
        lines = sum(1 for line in f if line.strip()) if kind == "ascii" else -1
    return viewpoint, points, kind, lines


def read_pcd(path: Path) -> FileScan:
    """One PCD file (ascii, binary or binary_compressed) through Open3D's tensor reader."""
    import open3d as o3d
    from scipy.spatial.transform import Rotation

    o3d.utility.set_verbosity_level(o3d.utility.VerbosityLevel.Error)
    cloud = o3d.t.io.read_point_cloud(str(path))
    if cloud.is_empty() or "positions" not in cloud.point:
        raise InputError("cannot read PCD (not a PCD file, truncated, or no points)", path)
    viewpoint, declared, kind, lines = _pcd_header(path)
    if kind == "ascii" and declared is not None and lines < declared:
        raise InputError(f"truncated PCD: {lines} of {declared} points", path)
    scan = FileScan(points=_finite(cloud.point.positions.numpy(), path))
    if viewpoint is not None and not np.allclose(viewpoint, [0, 0, 0, 1, 0, 0, 0]):
        qw, qx, qy, qz = viewpoint[3:]
        roll, pitch, yaw = Rotation.from_quat([qx, qy, qz, qw]).as_euler("ZYX")[::-1]
        scan.roll, scan.pitch, scan.yaw = float(roll), float(pitch), float(yaw)
        scan.position = viewpoint[:3].copy()
    return scan
