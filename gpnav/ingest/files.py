"""Scan files: PCD (through Open3D) and NPZ, one scan per file.

NPZ schema (``numpy.savez``): ``points`` (N, 3) float, metres, sensor frame (required);
optional ``stamp_ns`` (int, ns), ``roll``, ``pitch``, ``yaw`` (float, rad; R = Rz Ry Rx,
sensor-to-fixed), ``position`` (3,) in the fixed frame, ``frame_id`` (str).

PCD carries the attitude in its standard ``VIEWPOINT tx ty tz qw qx qy qz`` header line (the
sensor pose); the identity viewpoint, Open3D's default, means "unknown". PCD files have no stamp.

Neither reader trusts its file: a PCD header is checked against the file's size before Open3D
reads it (a binary file whose data runs longer than its header declares is read as PCL reads it,
the declared points, with one ``InputWarning``; a shorter one is refused), an NPZ is read
through ``gpnav.npzfile`` (headers against members, a size cap), and every array's dtype, shape
and values are checked; anything wrong is an ``InputError`` naming the file and the problem.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from gpnav.errors import InputError, InputWarning, first_line
from gpnav.ingest.attitude import first_bad_quaternion
from gpnav.ingest.scan import finite_rows
from gpnav.npzfile import load_npz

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
    with np.errstate(invalid="ignore", over="ignore"):  # garbage values become NaN, dropped
        points = np.asarray(points, dtype=np.float64)
    if points.ndim != 2 or points.shape[1] != 3:
        raise InputError(f"points must be (N, 3), got shape {points.shape}", path)
    return finite_rows(points)


MAX_STAMP_NS = 2**63 - 1
MAX_FRAME_ID = 256


def _number(array: np.ndarray, key: str, path: Path, size: int = 1) -> np.ndarray:
    """``array`` as ``size`` finite float64 numbers; InputError naming ``key`` otherwise."""
    if array.dtype.kind not in "iuf":
        raise InputError(f"NPZ {key!r} must be numbers, got dtype {array.dtype}", path)
    if array.size != size:
        raise InputError(f"NPZ {key!r} must hold {size} number(s), got shape {array.shape}", path)
    values = array.astype(np.float64).reshape(-1)
    if not np.isfinite(values).all():
        raise InputError(f"NPZ {key!r} must be finite, got {values.tolist()}", path)
    return values


def _stamp(array: np.ndarray, path: Path) -> int:
    if array.dtype.kind in "iu" and array.size == 1:
        value = int(array.reshape(-1)[0])
    else:
        value = _number(array, "stamp_ns", path)[0]
        if value != int(value):
            raise InputError(f"NPZ 'stamp_ns' must be whole nanoseconds, got {value!r}", path)
    if not 0 <= value <= MAX_STAMP_NS:
        raise InputError(f"NPZ 'stamp_ns' must be in 0..2^63-1 ns, got {value:g}", path)
    return int(value)


def _angle(data: dict[str, np.ndarray], key: str, path: Path) -> float | None:
    if key not in data:
        return None
    value = float(_number(data[key], key, path)[0])
    if abs(value) > 2 * np.pi:
        raise InputError(f"NPZ {key!r} must be an angle within +-2 pi rad, got {value:g}", path)
    return value


def npz_stamp_ns(path: Path) -> int | None:
    """The ``stamp_ns`` of an NPZ scan without reading its points, or None."""
    data = load_npz(path, {"stamp_ns"})
    return _stamp(data["stamp_ns"], path) if "stamp_ns" in data else None


def read_npz(path: Path) -> FileScan:
    """One NPZ scan (see the module docstring for the schema); every array's dtype, shape and
    values are checked (``InputError`` naming the array otherwise)."""
    data = load_npz(path, set(NPZ_KEYS))
    if "points" not in data:
        raise InputError(f"NPZ has no 'points' array (has: {sorted(data)})", path)
    points = data["points"]
    if points.dtype.kind not in "iuf":
        raise InputError(f"NPZ 'points' must be numbers, got dtype {points.dtype}", path)
    if points.shape[0:1] and points.shape[0] > MAX_POINTS:
        raise InputError(f"NPZ 'points' holds {points.shape[0]:,} (at most {MAX_POINTS:,})", path)
    frame_id = ""
    if "frame_id" in data:
        fid = data["frame_id"]
        if fid.dtype.kind not in "US" or fid.size != 1 or fid.dtype.itemsize > 4 * MAX_FRAME_ID:
            raise InputError(f"NPZ 'frame_id' must be one short string, got {fid.dtype}", path)
        frame_id = str(fid.reshape(-1)[0])
    return FileScan(
        points=_finite(points, path),
        stamp_ns=_stamp(data["stamp_ns"], path) if "stamp_ns" in data else None,
        roll=_angle(data, "roll", path),
        pitch=_angle(data, "pitch", path),
        yaw=_angle(data, "yaw", path),
        position=_number(data["position"], "position", path, 3) if "position" in data else None,
        frame_id=frame_id,
    )


MAX_POINTS = 50_000_000  # points one scan file may declare (a 128-beam LiDAR sweep is ~260k)
_PCD_HEADER_BYTES = 65_536
_PCD_SIZES = {"F": (4, 8), "I": (1, 2, 4, 8), "U": (1, 2, 4, 8)}


@dataclass
class PcdHeader:
    """The fields of a PCD header that say what the data holds and how much of it there is."""

    fields: list[str]
    sizes: list[int]
    counts: list[int]
    points: int
    kind: str  # ascii | binary | binary_compressed
    viewpoint: np.ndarray | None  # tx ty tz qw qx qy qz
    data_offset: int  # bytes before the data

    @property
    def point_bytes(self) -> int:
        return sum(s * c for s, c in zip(self.sizes, self.counts, strict=True))


def _pcd_ints(words: list[str], key: str, path: Path, low: int = 0) -> list[int]:
    if not words or not all(w.isdigit() for w in words) or min(int(w) for w in words) < low:
        raise InputError(f"bad PCD header: {key} must be integers >= {low}, got {words}", path)
    return [int(w) for w in words]


def _pcd_header(path: Path, size: int) -> PcdHeader:
    """Parse and check a PCD header against the file's size, before Open3D allocates anything.

    Raises ``InputError`` naming the first field that is missing, malformed or inconsistent.
    """
    with open(path, "rb") as f:
        head = f.read(_PCD_HEADER_BYTES)
    values: dict[str, list[str]] = {}
    offset = 0
    for raw in head.split(b"\n"):
        offset += len(raw) + 1
        words = raw.decode("ascii", "replace").split()
        if not words or words[0].startswith("#"):
            continue
        key = words[0].upper()
        values.setdefault(key, words[1:])
        if key == "DATA":
            break
    else:
        raise InputError("not a PCD file (no DATA line in its header)", path)
    fields = values.get("FIELDS", [])
    if not {"x", "y", "z"} <= set(fields):
        raise InputError(f"bad PCD header: FIELDS must include x, y and z, got {fields}", path)
    n = len(fields)
    sizes = _pcd_ints(values.get("SIZE", []), "SIZE", path, 1)
    types = [t.upper() for t in values.get("TYPE", [])]
    counts = _pcd_ints(values.get("COUNT", ["1"] * n), "COUNT", path, 1)
    if not len(sizes) == len(types) == len(counts) == n:
        raise InputError(
            f"bad PCD header: {n} FIELDS but {len(sizes)} SIZE, {len(types)} TYPE and "
            f"{len(counts)} COUNT values",
            path,
        )
    for name, t, sz in zip(fields, types, sizes, strict=True):
        if sz not in _PCD_SIZES.get(t, ()):
            raise InputError(f"bad PCD header: field {name!r} has TYPE {t} and SIZE {sz}", path)
    (width,) = _pcd_ints(values.get("WIDTH", [])[:1], "WIDTH", path)
    (height,) = _pcd_ints(values.get("HEIGHT", ["1"])[:1], "HEIGHT", path)
    (points,) = _pcd_ints(values.get("POINTS", [str(width * height)])[:1], "POINTS", path)
    if points != width * height:
        raise InputError(f"bad PCD header: POINTS {points} is not WIDTH x HEIGHT", path)
    if points == 0:
        raise InputError(f"PCD holds no points (WIDTH {width}, HEIGHT {height})", path)
    if points > MAX_POINTS:
        raise InputError(f"PCD declares {points} points (at most {MAX_POINTS:,})", path)
    viewpoint = None
    if "VIEWPOINT" in values:
        try:
            viewpoint = np.array([float(w) for w in values["VIEWPOINT"]])
        except ValueError:
            viewpoint = np.zeros(0)
        if viewpoint.shape != (7,) or not np.isfinite(viewpoint).all():
            raise InputError("bad PCD header: VIEWPOINT must be 7 finite numbers", path)
        _check_quaternion(viewpoint[3:], "VIEWPOINT", path)
    kind = (values["DATA"] or [""])[0].lower()
    header = PcdHeader(fields, sizes, counts, points, kind, viewpoint, min(offset, len(head)))
    data_bytes = size - header.data_offset
    if kind == "binary":
        need = points * header.point_bytes
        if data_bytes > need:  # PCL reads the declared points and ignores the rest
            warnings.warn(
                f"{path}: PCD data holds {data_bytes} bytes, {data_bytes - need} more than its "
                f"header's {points} points ({need} bytes); reading the declared points",
                InputWarning,
                stacklevel=2,
            )
        elif data_bytes < need:
            raise InputError(
                f"PCD data holds {data_bytes} bytes, its header declares {points} points "
                f"({need} bytes)",
                path,
            )
    elif kind == "binary_compressed":
        with open(path, "rb") as f:
            f.seek(header.data_offset)
            sizes_raw = f.read(8)
        if len(sizes_raw) < 8:
            raise InputError("truncated PCD: no compressed data", path)
        compressed, uncompressed = np.frombuffer(sizes_raw, "<u4")
        if int(uncompressed) != points * header.point_bytes:
            raise InputError(
                f"PCD compressed data unpacks to {int(uncompressed)} bytes, its header declares "
                f"{points} points ({points * header.point_bytes} bytes)",
                path,
            )
        if 8 + int(compressed) > data_bytes:
            raise InputError(
                f"truncated PCD: {data_bytes - 8} of {int(compressed)} compressed bytes", path
            )
    elif kind != "ascii":
        raise InputError(
            f"bad PCD header: DATA must be ascii, binary or binary_compressed, got {kind!r}", path
        )
    return header


def _check_quaternion(q: np.ndarray, what: str, path: Path) -> None:
    if first_bad_quaternion(q) is not None:
        norm = float(np.linalg.norm(q)) if np.isfinite(q).all() else float("nan")
        raise InputError(f"{what} quaternion {q.tolist()} has norm {norm:g}, not 1", path)


def read_pcd(path: Path) -> FileScan:
    """One PCD file (ascii, binary or binary_compressed) through Open3D's tensor reader.

    The header is checked against the file first (``_pcd_header``), so Open3D never reads
    past the data or allocates what a damaged header declares.
    """
    import open3d as o3d
    from scipy.spatial.transform import Rotation

    try:
        size = path.stat().st_size
    except OSError as exc:
        raise InputError(f"cannot read PCD ({exc.strerror or exc})", path) from None
    header = _pcd_header(path, size)
    if header.kind == "ascii":
        with open(path, "rb") as f:
            f.seek(header.data_offset)
            lines = sum(1 for line in f if line.strip())
        if lines < header.points:
            raise InputError(f"truncated PCD: {lines} of {header.points} points", path)
        if lines > header.points:
            raise InputError(f"PCD holds {lines} data lines for {header.points} points", path)
    o3d.utility.set_verbosity_level(o3d.utility.VerbosityLevel.Error)
    try:
        cloud = o3d.t.io.read_point_cloud(str(path))
    except RuntimeError as exc:  # Open3D's reader refuses what it cannot parse
        raise InputError(f"cannot read PCD ({first_line(exc)})", path) from None
    if cloud.is_empty() or "positions" not in cloud.point:
        raise InputError("cannot read PCD (not a PCD file, truncated, or no points)", path)
    positions = cloud.point.positions.numpy()
    if len(positions) != header.points:
        raise InputError(f"PCD yields {len(positions)} of {header.points} points", path)
    scan = FileScan(points=_finite(positions, path))
    viewpoint = header.viewpoint
    if viewpoint is not None and not np.allclose(viewpoint, [0, 0, 0, 1, 0, 0, 0]):
        qw, qx, qy, qz = viewpoint[3:]
        roll, pitch, yaw = Rotation.from_quat([qx, qy, qz, qw]).as_euler("ZYX")[::-1]
        scan.roll, scan.pitch, scan.yaw = float(roll), float(pitch), float(yaw)
        scan.position = viewpoint[:3].copy()
    return scan


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return text[0] if text and text[0] else type(exc).__name__
