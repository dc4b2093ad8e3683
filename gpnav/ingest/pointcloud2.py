"""sensor_msgs/PointCloud2: a vectorised decoder and an encoder, with no ROS dependency.

The decoder honours what real drivers emit: any field order and offsets, padding in
``point_step`` and ``row_step``, float32 or float64 coordinates, big-endian data and organised
clouds (``height > 1``). It builds one NumPy structured dtype from the field list and views the
byte buffer through it, so there is no loop over points. It accepts any object with the message's
attributes (a rosbags message or a ``Cloud``).

The encoder writes the same buffers (used by the bag writers and the tests); ``VELODYNE_LAYOUT``
and ``OUSTER_LAYOUT`` are the layouts of the two common drivers.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from gpnav.ingest.scan import finite_rows

# sensor_msgs/PointField datatype constants -> NumPy type codes (without byte order).
DATATYPES: dict[int, str] = {1: "i1", 2: "u1", 3: "i2", 4: "u2", 5: "i4", 6: "u4", 7: "f4", 8: "f8"}
DATATYPE_OF: dict[str, int] = {v: k for k, v in DATATYPES.items()}


@dataclass(frozen=True)
class PointField:
    """One field of a point: ``name``, byte ``offset``, ``datatype`` code, ``count``."""

    name: str
    offset: int
    datatype: int
    count: int = 1


@dataclass(frozen=True)
class CloudLayout:
    """A driver's point layout: its fields and ``point_step`` (bytes a point, with padding)."""

    fields: tuple[PointField, ...]
    point_step: int

    @classmethod
    def packed(cls, *parts: str | int) -> CloudLayout:
        """The layout of ``parts`` laid end to end: ``"name:code"`` a field of NumPy type
        ``code`` (``f4``, ``u2``, ...), an int that many bytes of padding."""
        fields, offset = [], 0
        for part in parts:
            if isinstance(part, int):
                offset += part
                continue
            name, code = part.split(":")
            fields.append(PointField(name, offset, DATATYPE_OF[code]))
            offset += np.dtype(code).itemsize
        return cls(tuple(fields), offset)


@dataclass
class Cloud:
    """A PointCloud2 body with the message's attribute names (``data`` is a uint8 array)."""

    height: int
    width: int
    fields: list[PointField]
    is_bigendian: bool
    point_step: int
    row_step: int
    data: np.ndarray
    is_dense: bool


VELODYNE_LAYOUT = CloudLayout.packed("x:f4", "y:f4", "z:f4", "intensity:f4", "ring:u2", "time:f4")
"""velodyne_pointcloud: x, y, z, intensity (float32), ring (uint16), time (float32), 22 bytes."""

OUSTER_LAYOUT = CloudLayout.packed(
    "x:f4", "y:f4", "z:f4", 4, "t:u4", "reflectivity:u2", "ring:u2", "ambient:u2", 2, "range:u4", 16
)
"""ouster-ros (legacy PCL point): 4 bytes of padding after z, 2 after ambient, 16 at the end."""

XYZ64_LAYOUT = CloudLayout.packed("x:f8", "y:f8", "z:f8")
"""Plain float64 x, y, z."""


def point_dtype(fields: Sequence[Any], point_step: int, big_endian: bool) -> np.dtype:
    """Structured dtype of one point (padding included) from PointField-like objects."""
    order = ">" if big_endian else "<"
    names, formats, offsets = [], [], []
    for f in fields:
        code = DATATYPES.get(int(f.datatype))
        if code is None:
            raise ValueError(f"field {f.name!r} has unknown PointField datatype {f.datatype}")
        if f.name in names:  # drivers sometimes repeat a padding name; keep the first
            continue
        count = int(f.count) if int(f.count) > 0 else 1
        names.append(f.name)
        formats.append((order + code, (count,)) if count > 1 else order + code)
        offsets.append(int(f.offset))
    return np.dtype(
        {"names": names, "formats": formats, "offsets": offsets, "itemsize": int(point_step)}
    )


def _view(cloud: Any) -> np.ndarray:
    """The cloud's points as a flat structured view in the wire byte order (no copy when the
    rows carry no padding). ``row_step`` x ``height`` is checked against the data first, so a
    damaged header never makes it allocate more than the message holds."""
    height, width = int(cloud.height), int(cloud.width)
    step, row_step = int(cloud.point_step), int(cloud.row_step)
    dtype = point_dtype(cloud.fields, step, bool(cloud.is_bigendian))
    raw = np.frombuffer(memoryview(np.ascontiguousarray(cloud.data, dtype=np.uint8)), np.uint8)
    if height * width == 0:
        return np.zeros(0, dtype=dtype)
    if row_step < width * step:
        raise ValueError(f"PointCloud2 row_step {row_step} < width {width} x point_step {step}")
    need = height * row_step
    if raw.size < need:
        raise ValueError(f"PointCloud2 data holds {raw.size} bytes, row_step x height needs {need}")
    if row_step == width * step:
        return raw[: height * width * step].view(dtype)
    rows = np.lib.stride_tricks.as_strided(
        raw, shape=(height, width * step), strides=(row_step, 1), writeable=False
    )
    return np.ascontiguousarray(rows).view(dtype).reshape(-1)


def read_fields(cloud: Any) -> np.ndarray:
    """All points of ``cloud`` as a flat structured array (native byte order), row-major.

    ``row_step`` padding at the end of each row is skipped. Raises ValueError when the buffer
    is shorter than ``row_step`` x ``height``.
    """
    view = _view(cloud)
    return view.astype(view.dtype.newbyteorder("="))


def decode_xyz(cloud: Any, drop_nonfinite: bool = True) -> np.ndarray:
    """x, y, z of ``cloud`` as (N, 3) float64; NaN and inf points dropped unless told otherwise."""
    names = {f.name for f in cloud.fields}
    missing = [c for c in "xyz" if c not in names]
    if missing:
        raise ValueError(f"PointCloud2 has no field {missing[0]!r} (fields: {sorted(names)})")
    view = _view(cloud)
    xyz = np.empty((view.size, 3), dtype=np.float64)
    with np.errstate(invalid="ignore", over="ignore"):  # garbage bytes may hold NaN or huge
        for i, c in enumerate("xyz"):
            xyz[:, i] = view[c]
    if drop_nonfinite:
        xyz = finite_rows(xyz)
    return xyz


def encode_pointcloud2(
    points: np.ndarray,
    layout: CloudLayout = VELODYNE_LAYOUT,
    values: Mapping[str, np.ndarray] | None = None,
    *,
    height: int = 1,
    big_endian: bool = False,
    row_padding: int = 0,
) -> Cloud:
    """Pack ``points`` (N, 3) and optional per-point ``values`` (by field name) into a Cloud.

    Fields not given are zero; padding bytes are zero. ``height > 1`` makes an organised cloud of
    ``N / height`` columns; ``row_padding`` adds bytes at the end of every row.
    """
    points = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    n = len(points)
    if height < 1 or n % height:
        raise ValueError(f"{n} points do not fill {height} rows")
    width = n // height
    dtype = point_dtype(layout.fields, layout.point_step, big_endian)
    packed = np.zeros(n, dtype=dtype)
    for i, c in enumerate("xyz"):
        packed[c] = points[:, i]
    for name, value in (values or {}).items():
        if name not in dtype.names:
            raise ValueError(f"layout has no field {name!r}")
        packed[name] = np.asarray(value)
    row_step = width * layout.point_step + row_padding
    body = np.frombuffer(packed.tobytes(), np.uint8).reshape(height, width * layout.point_step)
    if row_padding:
        body = np.concatenate([body, np.zeros((height, row_padding), np.uint8)], axis=1)
    return Cloud(
        height=height,
        width=width,
        fields=list(layout.fields),
        is_bigendian=big_endian,
        point_step=layout.point_step,
        row_step=row_step,
        data=np.ascontiguousarray(body).reshape(-1),
        is_dense=bool(np.isfinite(points).all()),
    )
