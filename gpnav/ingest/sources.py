"""One entry point for every scan input: ``open_source(path)`` -> a ``ScanSource`` of ``Scan``s.

The reader is chosen by an explicit table from the path's shape:

| input                                   | reader                           |
| --------------------------------------- | -------------------------------- |
| ``*.bag``                               | ROS1 bag (rosbags, Noetic types) |
| folder with ``metadata.yaml``           | ROS2 bag (sqlite3 or MCAP)       |
| ``*.db3``, ``*.mcap``                   | bare ROS2 storage file           |
| ``*.pcd``, ``*.npz``                    | one scan file                    |
| folder of / glob over ``.pcd``/``.npz`` | a sequence, in stamp order when  |
|                                         | every file has one, else by name |
"""

from __future__ import annotations

import glob
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from gpnav.errors import InputError
from gpnav.ingest.attitude import AttitudeOptions
from gpnav.ingest.files import FileScan, npz_stamp_ns, read_npz, read_pcd
from gpnav.ingest.scan import Scan
from gpnav.ingest.scan_source import ScanSource, wanted

BAG_SUFFIXES = {".bag": "ros1", ".db3": "ros2-sqlite3", ".mcap": "ros2-mcap"}
SCAN_FILE_SUFFIXES = {".pcd", ".npz"}


class ScanFileSource(ScanSource):
    """PCD and NPZ files, one scan each."""

    def __init__(self, path: Path, files: list[Path], options: AttitudeOptions) -> None:
        if options.source not in ("auto", "none"):
            raise InputError(
                f"scan files carry their own attitude; source {options.source!r} needs a bag", path
            )
        self.path = path
        self.kind = "scan-files"
        stamps = [npz_stamp_ns(f) if f.suffix.lower() == ".npz" else None for f in files]
        if len(files) > 1 and all(s is not None for s in stamps):
            order = sorted(range(len(files)), key=lambda i: (stamps[i], files[i].name))
            self.order = "stamp"
        else:
            order = sorted(range(len(files)), key=lambda i: str(files[i]))
            self.order = "name"
        self.files = [files[i] for i in order]
        self.count = len(self.files)
        self.use_attitude = options.source != "none"
        first = self._read(self.files[0])
        self.attitude_source = "file" if first.roll is not None and self.use_attitude else "none"

    @staticmethod
    def _read(path: Path) -> FileScan:
        return read_npz(path) if path.suffix.lower() == ".npz" else read_pcd(path)

    def scans(self, frames: range | None = None) -> Iterator[Scan]:
        for index, path in enumerate(self.files):
            if not wanted(index, frames):
                continue
            f = self._read(path)
            if not self.use_attitude:
                f.roll = f.pitch = f.yaw = f.position = None
            yield Scan(
                points=f.points,
                stamp_ns=f.stamp_ns if f.stamp_ns is not None else 0,
                frame_id=f.frame_id,
                roll=f.roll,
                pitch=f.pitch,
                yaw=f.yaw,
                position=f.position,
                index=index,
                source=str(path),
            )

    def describe(self) -> dict[str, Any]:
        suffixes = sorted({f.suffix.lower().lstrip(".") for f in self.files})
        return {
            "path": str(self.path),
            "kind": self.kind,
            "formats": suffixes,
            "frames": self.count,
            "order": self.order,
            "first_file": str(self.files[0]),
            "attitude_source": self.attitude_source,
        }


def _scan_files_in(folder: Path) -> list[Path]:
    return [p for p in folder.iterdir() if p.is_file() and p.suffix.lower() in SCAN_FILE_SUFFIXES]


def open_source(
    path: str | Path, topic: str | None = None, attitude: AttitudeOptions | None = None
) -> ScanSource:
    """Open any supported input (see the module table); ``topic`` picks the PointCloud2 topic of a
    bag with several. Raises InputError naming the file and the problem."""
    text = str(path)
    p = Path(path)
    source = _open(text, p, topic, attitude or AttitudeOptions())
    if topic is not None and isinstance(source, ScanFileSource):
        raise InputError(f"a topic ({topic!r}) picks a bag's cloud; this input is scan files", p)
    return source


def _open(text: str, p: Path, topic: str | None, attitude: AttitudeOptions) -> ScanSource:
    if any(c in text for c in "*?[") and not p.exists():
        files = sorted(Path(m) for m in glob.glob(text))
        files = [f for f in files if f.is_file() and f.suffix.lower() in SCAN_FILE_SUFFIXES]
        if not files:
            raise InputError("no .pcd or .npz file matches this pattern", text)
        return ScanFileSource(p, files, attitude)
    if not p.exists():
        raise InputError("no such file or folder", p)
    if p.is_dir():
        if (p / "metadata.yaml").is_file():
            from gpnav.ingest.bags import BagSource

            if p.suffix == ".bag":  # rosbags takes any *.bag path for ROS1
                raise InputError("a ROS2 bag folder must not be named *.bag; rename it", p)

            return BagSource(p, "ros2", topic, attitude)
        files = _scan_files_in(p)
        if not files:
            raise InputError(
                "folder is neither a ROS2 bag (no metadata.yaml) nor holds .pcd or .npz files", p
            )
        return ScanFileSource(p, files, attitude)
    suffix = p.suffix.lower()
    if suffix in BAG_SUFFIXES:
        from gpnav.ingest.bags import BagSource

        return BagSource(p, BAG_SUFFIXES[suffix], topic, attitude)
    if suffix in SCAN_FILE_SUFFIXES:
        return ScanFileSource(p, [p], attitude)
    raise InputError(
        f"unknown format {p.suffix or '(no suffix)'!r} "
        "(known: .bag, .db3, .mcap, ROS2 bag folder, .pcd, .npz, folder or glob of scans)",
        p,
    )


def point_statistics(source: ScanSource, max_frames: int = 50) -> dict[str, Any]:
    """Point counts and x, y, z ranges over the first ``max_frames`` frames (all when 0)."""
    frames = range(max_frames) if max_frames > 0 else None
    counts, lo, hi, ranges = [], [], [], []
    for scan in source.scans(frames):
        if len(scan.points) == 0:
            topic = getattr(source, "cloud_topic", None)
            where = f"frame {scan.index}" + (f" of {topic}" if topic else "")
            raise InputError(f"{where} has no finite point", source.path)
        counts.append(len(scan.points))
        lo.append(scan.points.min(axis=0))
        hi.append(scan.points.max(axis=0))
        ranges.append(np.linalg.norm(scan.points, axis=1).max())
    if not counts:
        return {"frames_read": 0}
    lo_all, hi_all = np.min(lo, axis=0), np.max(hi, axis=0)
    return {
        "frames_read": len(counts),
        "points_min": int(np.min(counts)),
        "points_median": float(np.median(counts)),
        "points_max": int(np.max(counts)),
        "x_m": (float(lo_all[0]), float(hi_all[0])),
        "y_m": (float(lo_all[1]), float(hi_all[1])),
        "z_m": (float(lo_all[2]), float(hi_all[2])),
        "max_range_m": float(np.max(ranges)),
    }


def inspect_input(path: str | Path, topic: str | None = None, max_frames: int = 50) -> dict:
    """``describe()`` of the input plus ``point_statistics`` under ``"points"`` (gpnav info)."""
    source = open_source(path, topic)
    summary = source.describe()
    summary["points"] = point_statistics(source, max_frames)
    return summary
