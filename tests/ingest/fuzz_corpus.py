"""A seeded corpus of damaged and hostile scan inputs, built from the sample data.

``build_bases(dir)`` writes one small valid input of every kind gpnav reads (ROS1 bag, ROS2
MCAP folder with and without zstd chunks, bare MCAP, ROS2 sqlite3 folder and bare ``.db3``, PCD
in three encodings, NPZ) from the frames of ``data/sample``, with the real writers.
``mutated_inputs(bases, dir, n, seed)`` yields ``n`` mutated copies: byte flips, truncations,
zeroed, duplicated and random ranges, and hostile header fields and array contents (a PCD
``POINTS 1000000000000``, an MCAP record length of 2^63, a PointCloud2 ``row_step`` of 2^32 - 1,
zero-norm quaternions, an NPZ whose header declares 3e11 elements ...).

``read_input(path, cfg, map_frames)`` runs one input through the library as ``gpnav info`` and
``gpnav map`` do (open, describe, every scan, ``map_scan`` when asked) and returns the outcome:
``"accepted"`` or ``"input-error"``; any other exception propagates. Used by
``tests/ingest/test_fuzz.py`` and ``benchmarks/fuzz_inputs.py``.
"""

from __future__ import annotations

import io
import shutil
import struct
import zipfile
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from gpnav.config import GpnavConfig, load_config
from gpnav.errors import FitError, InputError
from gpnav.ingest.files import read_npz
from gpnav.ingest.pointcloud2 import VELODYNE_LAYOUT
from gpnav.ingest.scan import Scan
from gpnav.ingest.writers import write_bag, write_npz_scan, write_pcd

SAMPLE = Path(__file__).resolve().parents[2] / "data" / "sample"
POINTS_PER_SCAN = 400


@dataclass
class Mutant:
    """One corpus entry: the input path, its base kind and what was done to it."""

    path: Path
    base: str
    mutation: str


def sample_scans(frames: int = 2, points: int = POINTS_PER_SCAN) -> list[Scan]:
    """The first ``frames`` sample NPZ frames with ``points`` points each (a seeded subset)."""
    rng = np.random.default_rng(0)
    scans = []
    for i in range(frames):
        f = read_npz(SAMPLE / "npz" / f"frame_{i:03d}.npz")
        keep = np.sort(rng.choice(len(f.points), min(points, len(f.points)), replace=False))
        scans.append(
            Scan(
                f.points[keep],
                int(f.stamp_ns or 0),
                "velodyne",
                f.roll,
                f.pitch,
                f.yaw,
                f.position,
                index=i,
            )
        )
    return scans


def build_bases(folder: Path) -> dict[str, Path]:
    """One valid input of every kind, by name."""
    folder.mkdir(parents=True, exist_ok=True)
    scans = sample_scans()
    bases = {
        "ros1": write_bag(folder / "base.bag", scans, kind="ros1", tf=True),
        "mcap": write_bag(folder / "base_mcap", scans, kind="mcap"),
        "mcap-zstd": write_bag(folder / "base_zstd", scans, kind="mcap", compress=True),
        "db3": write_bag(folder / "base_db3", scans, kind="ros2-sqlite"),
    }
    bases["mcap-file"] = next(bases["mcap"].glob("*.mcap"))
    bases["db3-file"] = next(bases["db3"].glob("*.db3"))
    for encoding in ("ascii", "binary", "binary_compressed"):
        bases[f"pcd-{encoding}"] = write_pcd(folder / f"base_{encoding}.pcd", scans[0], encoding)
    bases["npz"] = write_npz_scan(folder / "base.npz", scans[0])
    return bases


def _storage(path: Path) -> Path:
    """The file of a bag to mutate: the bag itself, or a ROS2 folder's storage file."""
    if path.is_file():
        return path
    return next(p for p in path.iterdir() if p.suffix in (".mcap", ".db3"))


# -- byte-level mutations ----------------------------------------------------------------------


def _flip(data: bytes, rng: np.random.Generator) -> tuple[bytes, str]:
    b = bytearray(data)
    k = int(rng.integers(1, 9))
    for pos in rng.integers(0, len(b), k):
        b[pos] ^= int(rng.integers(1, 256))
    return bytes(b), f"flip {k} bytes"


def _truncate(data: bytes, rng: np.random.Generator) -> tuple[bytes, str]:
    n = int(rng.integers(0, len(data)))
    return data[:n], f"truncate to {n} of {len(data)} bytes"


def _zero(data: bytes, rng: np.random.Generator) -> tuple[bytes, str]:
    start = int(rng.integers(0, len(data)))
    length = int(rng.integers(1, 512))
    b = bytearray(data)
    b[start : start + length] = bytes(len(b[start : start + length]))
    return bytes(b), f"zero {length} bytes at {start}"


def _duplicate(data: bytes, rng: np.random.Generator) -> tuple[bytes, str]:
    start = int(rng.integers(0, len(data)))
    length = int(rng.integers(1, 1024))
    return data[: start + length] + data[start : start + length] + data[start + length :], (
        f"duplicate {length} bytes at {start}"
    )


def _garbage(data: bytes, rng: np.random.Generator) -> tuple[bytes, str]:
    start = int(rng.integers(0, len(data)))
    length = int(rng.integers(1, 256))
    b = bytearray(data)
    chunk = rng.integers(0, 256, length, dtype=np.uint8).tobytes()
    b[start : start + length] = chunk[: len(b[start : start + length])]
    return bytes(b), f"random {length} bytes at {start}"


BYTE_MUTATIONS: tuple[Callable[[bytes, np.random.Generator], tuple[bytes, str]], ...] = (
    _flip,
    _truncate,
    _zero,
    _duplicate,
    _garbage,
)

# -- hostile header fields and contents --------------------------------------------------------

HUGE = (2**63, 2**64 - 1, 2**40, 2**32 - 1, 10**12)


def _pcd_hostile(data: bytes, rng: np.random.Generator) -> tuple[bytes, str]:
    head, sep, body = data.partition(b"\nDATA ")
    lines = head.split(b"\n")
    points = int(next(ln for ln in lines if ln.startswith(b"POINTS")).split()[1])
    choices = {
        b"POINTS": [
            b"POINTS 1000000000000",
            f"POINTS {points - 100}".encode(),
            f"POINTS {points + 100}".encode(),
            b"POINTS -5",
            b"POINTS 0",
            b"POINTS x",
        ],
        b"WIDTH": [b"WIDTH 0", b"WIDTH 1000000000000", f"WIDTH {points - 100}".encode()],
        b"TYPE": [b"TYPE X F F", b"TYPE F F", b"TYPE I I I", b"TYPE"],
        b"SIZE": [b"SIZE 3 4 4", b"SIZE 8 8 8", b"SIZE 0 4 4", b"SIZE 4 4"],
        b"COUNT": [b"COUNT 0 1 1", b"COUNT 2 1 1", b"COUNT 1000000000 1 1"],
        b"FIELDS": [b"FIELDS x y", b"FIELDS a b c", b"FIELDS x y z w"],
        b"VIEWPOINT": [
            b"VIEWPOINT 0 0 0 0 0 0 0",
            b"VIEWPOINT 0 0 0 inf 0 0 0",
            b"VIEWPOINT 0 0 0 nan 0 0 0",
            b"VIEWPOINT 1e400 0 0 1 0 0 0",
            b"VIEWPOINT 0 0 0 1 0 0",
            b"VIEWPOINT 0 0 0 5 0 0 0",
        ],
        b"HEIGHT": [b"HEIGHT 0", b"HEIGHT 2"],
    }
    keys = list(choices)
    key = keys[int(rng.integers(len(keys)))]
    value = choices[key][int(rng.integers(len(choices[key])))]
    lines = [value if ln.split(b" ")[0] == key else ln for ln in lines]
    if rng.random() < 0.1:
        return b"\n".join(lines) + b"\nDATA " + b"binary_weird\n" + body, "DATA binary_weird"
    return b"\n".join(lines) + sep + body, value.decode()


def _npy_bytes(shape: tuple[int, ...], dtype: str, data: bytes) -> bytes:
    out = io.BytesIO()
    np.lib.format.write_array_header_1_0(
        out, {"descr": dtype, "fortran_order": False, "shape": shape}
    )
    return out.getvalue() + data


def _zip(members: dict[str, bytes], stored: bool = False) -> bytes:
    out = io.BytesIO()
    method = zipfile.ZIP_STORED if stored else zipfile.ZIP_DEFLATED
    with zipfile.ZipFile(out, "w", method) as zf:
        for name, data in members.items():
            zf.writestr(name + ".npy", data)
    return out.getvalue()


def _npy(array: np.ndarray) -> bytes:
    out = io.BytesIO()
    np.save(out, array, allow_pickle=False)
    return out.getvalue()


def npz_hostile(points: np.ndarray, which: str) -> bytes:
    """An NPZ archive (bytes) with one hostile array or header, by name."""
    good = {"points": _npy(points), "stamp_ns": _npy(np.int64(1_700_000_000_000_000_000))}
    structured = np.zeros(len(points), dtype=[("x", "f4"), ("y", "f4"), ("z", "f4")])
    cases = {
        "empty roll": {**good, "roll": _npy(np.zeros(0))},
        "empty stamp_ns": {**good, "stamp_ns": _npy(np.zeros(0, np.int64))},
        "stamp_ns 1e30": {**good, "stamp_ns": _npy(np.float64(1e30))},
        "stamp_ns inf": {**good, "stamp_ns": _npy(np.float64(np.inf))},
        "stamp_ns -1": {**good, "stamp_ns": _npy(np.int64(-1))},
        "roll nan": {**good, "roll": _npy(np.float64(np.nan)), "pitch": _npy(np.float64(0))},
        "roll 1e300": {**good, "roll": _npy(np.float64(1e300)), "pitch": _npy(np.float64(0))},
        "structured points": {**good, "points": _npy(structured)},
        "points (N, 2)": {**good, "points": _npy(points[:, :2])},
        "points strings": {**good, "points": _npy(np.array(["a", "b", "c"]))},
        "points bool": {**good, "points": _npy(np.ones((5, 3), bool))},
        "points complex": {**good, "points": _npy(points.astype(np.complex128))},
        "points all nan": {**good, "points": _npy(np.full((20, 3), np.nan))},
        "points empty": {**good, "points": _npy(np.zeros((0, 3)))},
        "position (2,)": {**good, "position": _npy(np.zeros(2))},
        "position inf": {**good, "position": _npy(np.array([np.inf, 0, 0]))},
        "frame_id number": {**good, "frame_id": _npy(np.arange(5))},
        "no points": {"stamp_ns": good["stamp_ns"]},
        "header declares 3e11 elements": {
            **good,
            "points": _npy_bytes((100_000_000_000, 3), "<f8", points.tobytes()),
        },
        "header shape (-1, 3)": {**good, "points": _npy_bytes((-1, 3), "<f8", b"")},
        "header garbage": {**good, "points": b"\x93NUMPY\x01\x00\x10\x00{'descr': 'x'   }\n"},
        "npy version 9": {**good, "points": b"\x93NUMPY\x09\x00" + good["points"][8:]},
    }
    if which == "bare npy":
        return _npy(points)
    return _zip(cases[which], stored=which.startswith("header"))


NPZ_HOSTILE = (
    "empty roll",
    "empty stamp_ns",
    "stamp_ns 1e30",
    "stamp_ns inf",
    "stamp_ns -1",
    "roll nan",
    "roll 1e300",
    "structured points",
    "points (N, 2)",
    "points strings",
    "points bool",
    "points complex",
    "points all nan",
    "points empty",
    "position (2,)",
    "position inf",
    "frame_id number",
    "no points",
    "header declares 3e11 elements",
    "header shape (-1, 3)",
    "header garbage",
    "npy version 9",
    "bare npy",
)


def mcap_records(data: bytes) -> list[tuple[int, int, int]]:
    """(offset, opcode, length) of the top-level records of an MCAP file."""
    out, pos = [], 8
    while pos + 9 <= len(data) - 8:
        op = data[pos]
        (length,) = struct.unpack_from("<Q", data, pos + 1)
        out.append((pos, op, length))
        pos += 9 + length
    return out


def _mcap_hostile(data: bytes, rng: np.random.Generator) -> tuple[bytes, str]:
    records = mcap_records(data)
    offset, op, _ = records[int(rng.integers(len(records)))]
    b = bytearray(data)
    if op == 0x06 and rng.random() < 0.5:  # a chunk's uncompressed size, or its compressed bytes
        if rng.random() < 0.5:
            value = int(HUGE[int(rng.integers(len(HUGE)))])
            struct.pack_into("<Q", b, offset + 9 + 16, value)
            return bytes(b), f"chunk uncompressed_size {value}"
        start = offset + 9 + 60
        for pos in rng.integers(start, min(start + 200, len(b)), 4):
            b[pos] ^= 0x5A
        return bytes(b), "broken chunk bytes"
    value = int(HUGE[int(rng.integers(len(HUGE)))])
    struct.pack_into("<Q", b, offset + 1, value)
    return bytes(b), f"record 0x{op:02x} length {value}"


def _sqlite_hostile(data: bytes, rng: np.random.Generator) -> tuple[bytes, str]:
    page = 4096
    pages = max(1, len(data) // page)
    k = int(rng.integers(0, pages))
    b = bytearray(data)
    start = k * page + int(rng.integers(0, 100))
    b[start : start + 64] = rng.integers(0, 256, 64, dtype=np.uint8).tobytes()[
        : len(b[start : start + 64])
    ]
    return bytes(b), f"damaged sqlite page {k}"


def hostile_bag(
    path: Path,
    kind: str,
    scans: list[Scan],
    what: str,
    rng: np.random.Generator,
    quat: str | None = None,
) -> Path:
    """A bag whose cloud header or attitude messages hold hostile values (written by rosbags)."""
    from gpnav.ingest.writers import BagWriter

    bad_q = {
        "zero": np.zeros(4),
        "inf": np.array([0.0, 0.0, np.inf, 1.0]),
        "nan": np.array([np.nan, 0.0, 0.0, 1.0]),
        "norm 3": np.array([0.0, 0.0, 0.0, 3.0]),
    }
    q_name = quat or list(bad_q)[int(rng.integers(len(bad_q)))]
    with BagWriter(path, kind) as bag:
        build = bag.build
        for i, scan in enumerate(scans):
            stamp = int(scan.stamp_ns)
            imu = build.imu(scan, "velodyne", False)
            odom = build.odometry(scan, "odom", "velodyne")
            cloud = build.cloud(scan, "velodyne", VELODYNE_LAYOUT)
            if i == len(scans) - 1:
                if what == "imu quaternion":
                    imu.orientation = build.quaternion(bad_q[q_name])
                elif what == "odometry quaternion":
                    odom.pose.pose.orientation = build.quaternion(bad_q[q_name])
                elif what == "odometry position inf":
                    odom.pose.pose.position.x = float("inf")
                elif what == "row_step 2^32-1":
                    cloud.row_step = 2**32 - 1
                elif what == "height 2^31":
                    cloud.height = 2**31
                elif what == "width huge":
                    cloud.width = 2**32 - 1
                elif what == "point_step 0":
                    cloud.point_step = 0
                elif what == "field offset beyond point_step":
                    cloud.fields[2].offset = 10_000
                elif what == "field datatype 99":
                    cloud.fields[0].datatype = 99
                elif what == "field count huge":
                    cloud.fields[0].count = 2**31
                elif what == "no z field":
                    cloud.fields = cloud.fields[:2]
            bag.put("/imu/data", "sensor_msgs/msg/Imu", imu, stamp)
            if what.startswith("odometry"):
                bag.put("/odom", "nav_msgs/msg/Odometry", odom, stamp)
            bag.put("/velodyne_points", "sensor_msgs/msg/PointCloud2", cloud, stamp)
    return path


BAG_HOSTILE = (
    "imu quaternion",
    "odometry quaternion",
    "odometry position inf",
    "row_step 2^32-1",
    "height 2^31",
    "width huge",
    "point_step 0",
    "field offset beyond point_step",
    "field datatype 99",
    "field count huge",
    "no z field",
)


def _copy_base(base: Path, target: Path) -> Path:
    if base.is_dir():
        shutil.copytree(base, target)
    else:
        shutil.copyfile(base, target)
    return target


def mutated_inputs(bases: dict[str, Path], folder: Path, n: int, seed: int = 0) -> Iterator[Mutant]:
    """``n`` mutated inputs, in ``folder``, cycling over the base kinds; seeded."""
    rng = np.random.default_rng(seed)
    folder.mkdir(parents=True, exist_ok=True)
    names = sorted(bases)
    scans = sample_scans()
    for i in range(n):
        base_name = names[i % len(names)]
        base = bases[base_name]
        suffix = base.suffix if base.is_file() else ""
        target = folder / f"m{i:04d}_{base_name}{suffix}"
        structural = rng.random() < 0.35
        if base_name == "npz" and structural:
            which = NPZ_HOSTILE[int(rng.integers(len(NPZ_HOSTILE)))]
            target.write_bytes(npz_hostile(scans[0].points, which))
            yield Mutant(target, base_name, which)
            continue
        if base_name in ("ros1", "mcap", "db3") and structural and rng.random() < 0.5:
            what = BAG_HOSTILE[int(rng.integers(len(BAG_HOSTILE)))]
            kind = {"ros1": "ros1", "mcap": "mcap", "db3": "ros2-sqlite"}[base_name]
            hostile_bag(target, kind, scans, what, rng)
            yield Mutant(target, base_name, what)
            continue
        _copy_base(base, target)
        storage = _storage(target)
        data = storage.read_bytes()
        if structural and base_name.startswith("pcd"):
            data, what = _pcd_hostile(data, rng)
        elif structural and base_name.startswith("mcap"):
            data, what = _mcap_hostile(data, rng)
        elif structural and base_name.startswith("db3"):
            data, what = _sqlite_hostile(data, rng)
        else:
            mutate = BYTE_MUTATIONS[int(rng.integers(len(BYTE_MUTATIONS)))]
            data, what = mutate(data, rng)
        if target.is_dir() and rng.random() < 0.05:  # now and then the metadata instead
            meta = target / "metadata.yaml"
            text, what = _flip(meta.read_bytes(), rng)
            meta.write_bytes(text)
            what = "metadata.yaml: " + what
        else:
            storage.write_bytes(data)
        yield Mutant(target, base_name, what)


def small_config() -> GpnavConfig:
    """A configuration that maps a frame in a few tens of milliseconds."""
    return load_config(
        overrides={
            "grid": {"width_m": 4.0, "height_m": 4.0},
            "sgp": {"inducing_points": 16, "iterations": 4, "max_points": 300},
            "preprocess": {"memory_scans": 0},
        }
    )


def read_input(path: Path, cfg: GpnavConfig | None = None, map_frames: bool = False) -> str:
    """Open, describe and read every scan of ``path`` (and map each with ``map_scan`` when
    ``map_frames``): ``"accepted"`` or ``"input-error"``; anything else propagates."""
    from gpnav.ingest.sources import open_source, point_statistics
    from gpnav.mapping.pipeline import map_scan
    from gpnav.mapping.sgp import SGPElevationMap

    try:
        source = open_source(path)
        source.describe()
        point_statistics(source)
        if map_frames:
            cfg = cfg or small_config()
            model = SGPElevationMap(cfg.sgp)
            for scan in source.scans():
                try:
                    map_scan(scan, cfg, model)
                except FitError:
                    model.reset()
    except InputError:
        return "input-error"
    return "accepted"
