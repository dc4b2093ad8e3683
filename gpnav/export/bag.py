"""``gpnav export``: map, mosaic, plan and trial folders into one ROS2 MCAP bag (rosbags).

A folder comes as an ``ExportFolder``: the files it holds by kind, found by the folder's owner
(the run layer knows the layout). What a folder holds decides what is written (it may hold
several):

- ``frames/frame_NNNNNN.npz`` (``gpnav map``): per frame, at its stamp, ``grid_map`` (GridMap,
  all six layers by name), ``grid`` (foxglove Grid, the same layers as FLOAT32 fields) and
  ``traversability`` (OccupancyGrid), in the map frame; with a pose, ``/tf`` world -> map frame
  (the levelled sensor frame: position and yaw) -> sensor (roll and pitch);
- ``mosaic.npz`` (``gpnav mosaic``): the same three messages in the world frame;
- ``plan.json`` (``gpnav plan``) and ``plans/frame_NNNNNN.json`` (per-frame plans): ``plan``
  (Path through the waypoints, in the plan's frame) at its map frame's stamp;
- ``trajectories/trial_NNN.npz`` (``gpnav trial``): ``trial_NNN/odometry`` (Odometry, the
  robot's pose and measured velocity at the control rate), ``/tf`` world -> robot, and
  ``trial_NNN/plan`` per plan at its time (trial time, from 0 s).

Topics are ``/gpnav/<folder name>/...``. Frame ids: the world frame (``world_frame``), the map
frame (``frame_id``), ``sensor`` and ``trial_NNN/base_link``; when several folders are
exported together every frame id but the world's is prefixed with ``<folder name>/`` so their
transforms do not clash. Map topics are recorded with a latched QoS (reliable, transient local,
depth 1), as a map server offers maps. The bag folder (``metadata.yaml`` + one ``.mcap``) is
written beside its target and moved into place when complete.
"""

from __future__ import annotations

import os
import re
import shutil
import tempfile
from collections import Counter
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from gpnav.atomic import read_json_object
from gpnav.errors import InputError, OutputError
from gpnav.export import messages as M
from gpnav.grid import GridGeometry
from gpnav.mapping.local_map import LocalMap
from gpnav.mapping.mosaic import Mosaic
from gpnav.npzfile import load_npz

NS_PER_S = 1_000_000_000
Item = tuple[int, str, str, Any]  # (stamp_ns, topic, msgtype, message)


@dataclass
class ExportFolder:
    """The files of one folder that a bag is made of, by kind (module docstring)."""

    path: Path
    frames: dict[int, Path] = field(default_factory=dict)  # map frames by index, in order
    plans: dict[int, Path] = field(default_factory=dict)  # per-frame plans by frame index
    mosaic: Path | None = None
    plan: Path | None = None
    trajectories: dict[int, Path] = field(default_factory=dict)  # by trial, in order

    @property
    def empty(self) -> bool:
        """True when the folder holds nothing ``export_bag`` writes."""
        return not (self.frames or self.plans or self.mosaic or self.plan or self.trajectories)


@dataclass
class ExportResult:
    """What ``export_bag`` wrote: the bag folder, its MCAP file, messages per topic."""

    out_dir: Path
    mcap: Path
    topics: dict[str, int] = field(default_factory=dict)
    runs: list[Path] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)

    @property
    def message_count(self) -> int:
        return sum(self.topics.values())


def ros_name(text: str) -> str:
    """``text`` as a valid ROS name token: letters, digits and underscores, not digit-first."""
    name = re.sub(r"[^A-Za-z0-9_]", "_", text).strip("_") or "run"
    return f"r{name}" if name[0].isdigit() else name


def run_names(runs: list[Path]) -> list[str]:
    """The ROS name of each folder (``ros_name`` of its name), ``_2``, ``_3``... on repeats."""
    names: list[str] = []
    for run in runs:
        base = ros_name(run.resolve().name)
        name, k = base, 1
        while name in names:
            k += 1
            name = f"{base}_{k}"
        names.append(name)
    return names


@dataclass
class _Frames:
    """The frame ids of one exported folder."""

    world: str
    prefix: str
    map_id: str

    @property
    def map(self) -> str:
        return self.prefix + self.map_id

    @property
    def sensor(self) -> str:
        return self.prefix + "sensor"

    def trial(self, trial: int) -> str:
        """The name of trial ``trial``'s topics and robot frame."""
        return f"trial_{trial:03d}"

    def robot(self, trial: int) -> str:
        return f"{self.prefix}{self.trial(trial)}/base_link"


def _waypoints(doc: dict[str, Any], path: Path) -> np.ndarray:
    try:
        points = np.asarray(doc.get("waypoints") or [], dtype=np.float64).reshape(-1, 3)
    except (TypeError, ValueError) as exc:
        raise InputError("waypoints are not a list of (x, y, z)", path) from exc
    if not np.isfinite(points).all():
        raise InputError("waypoints are not finite", path)
    return points


def _pose(value: Any, path: Path) -> np.ndarray | None:
    """A plan's ``map_pose``: six finite numbers, or None."""
    if value is None:
        return None
    try:
        pose = np.asarray(value, dtype=np.float64).reshape(6)
    except (TypeError, ValueError):
        raise InputError("map_pose is not six numbers (x, y, z, roll, pitch, yaw)", path) from None
    if not np.isfinite(pose).all():
        raise InputError("map_pose is not finite", path)
    return pose


class _Exporter:
    """Turns folders into time-stamped messages (``Item``s)."""

    def __init__(self, store: Any, world_frame: str, frame_id: str) -> None:
        self.build = M.Messages(store)
        self.world_frame = world_frame
        self.frame_id = frame_id
        self.notes: list[str] = []

    def map_tf(self, stamp_ns: int, pose: np.ndarray, frames: _Frames) -> Any:
        """world -> map frame (position, yaw) -> sensor (roll, pitch)."""
        b = self.build
        x, y, z, roll, pitch, yaw = (float(v) for v in pose)
        return b.tf(
            [
                b.transform(
                    stamp_ns, frames.world, frames.map, (x, y, z), M.quaternion_rpy(0.0, 0.0, yaw)
                ),
                b.transform(
                    stamp_ns, frames.map, frames.sensor, (0, 0, 0), M.quaternion_rpy(roll, pitch, 0)
                ),
            ]
        )

    def layers(
        self,
        topic: str,
        layers: dict[str, np.ndarray],
        geometry: GridGeometry,
        occupancy: np.ndarray,
        stamp_ns: int,
        frame_id: str,
    ) -> Iterator[Item]:
        b = self.build
        yield (
            stamp_ns,
            f"{topic}/grid_map",
            M.GRID_MAP,
            b.grid_map(layers, geometry, stamp_ns, frame_id),
        )
        yield (
            stamp_ns,
            f"{topic}/grid",
            M.FOXGLOVE_GRID,
            b.foxglove_grid(layers, geometry, stamp_ns, frame_id),
        )
        yield (
            stamp_ns,
            f"{topic}/traversability",
            M.OCCUPANCY_GRID,
            b.occupancy_grid(occupancy, geometry, stamp_ns, frame_id),
        )

    def frame(self, path: Path, topic: str, frames: _Frames) -> Iterator[Item]:
        m = LocalMap.load(path)
        masked = m.sigma > m.sigma_crit_m
        occupancy = M.occupancy_values(m["traversability"], masked)
        yield from self.layers(topic, m.layers, m.geometry, occupancy, m.stamp_ns, frames.map)
        if m.pose is not None:
            yield m.stamp_ns, "/tf", M.TF, self.map_tf(m.stamp_ns, m.pose, frames)

    def mosaic(self, path: Path, topic: str, frames: _Frames) -> Iterator[Item]:
        mosaic = Mosaic.load(path)
        masked = ~(mosaic.count > 0) | (mosaic.sigma > mosaic.sigma_crit_m)
        occupancy = M.occupancy_values(mosaic["traversability"], masked)
        yield from self.layers(
            topic, mosaic.layers, mosaic.geometry, occupancy, mosaic.stamp_ns, frames.world
        )

    def plan(
        self,
        path: Path,
        topic: str,
        frames: _Frames,
        map_frames: dict[int, Path],
        index: int | None = None,
        frame_stamp_ns: int | None = None,
    ) -> Iterator[Item]:
        """A plan document (made on frame ``index``, else on the frame it names) as a Path at its
        map frame's stamp (``frame_stamp_ns`` when that frame is exported with it; its tf too
        otherwise)."""
        doc = read_json_object(path)
        points = _waypoints(doc, path)
        if frame_stamp_ns is None:
            stamp_ns = self._plan_stamp(doc, path, map_frames, index)
        else:
            stamp_ns = frame_stamp_ns
        if doc.get("frame") == "world":
            frame_id = frames.world
        else:
            frame_id = frames.map
            pose = _pose(doc.get("map_pose"), path)
            if pose is not None and frame_stamp_ns is None:
                yield stamp_ns, "/tf", M.TF, self.map_tf(stamp_ns, pose, frames)
        yield stamp_ns, topic, M.PATH, self.build.path(points, stamp_ns, frame_id)

    def _plan_stamp(
        self, doc: dict[str, Any], path: Path, map_frames: dict[int, Path], index: int | None
    ) -> int:
        """The stamp of the map frame a plan was made on: its source file, else the frame of
        the same index among ``map_frames``; 0 (and a note) when neither is there."""
        candidates = []
        if isinstance(doc.get("source"), str) and doc["source"].endswith(".npz"):
            candidates.append(Path(doc["source"]))
        if index is None:
            index = doc.get("map_frame_index")
        if isinstance(index, int) and index in map_frames:
            candidates.append(map_frames[index])
        for c in candidates:
            if c.is_file():
                try:
                    with np.load(c, allow_pickle=False) as npz:
                        return int(npz["stamp_ns"])
                except Exception:  # not a frame file after all: try the next candidate
                    continue
        self.notes.append(f"{path}: its map frame was not found; Path written at stamp 0")
        return 0

    def trial(self, path: Path, topic: str, frames: _Frames, trial: int) -> Iterator[Item]:
        data = load_npz(path)
        missing = [k for k in ("t", "x", "y", "z", "roll", "pitch", "yaw") if k not in data]
        if missing:
            raise InputError(f"not a gpnav trajectory (missing {', '.join(missing)})", path)
        t_ns = np.rint(np.asarray(data["t"], float) * NS_PER_S).astype(np.int64)
        xyz = np.column_stack([data["x"], data["y"], data["z"]])
        q = M.quaternion_rpy(data["roll"], data["pitch"], data["yaw"])
        v = data.get("v", np.zeros(len(t_ns)))
        w = data.get("w", np.zeros(len(t_ns)))
        robot = frames.robot(trial)
        name = f"{topic}/{frames.trial(trial)}"
        plans = []
        if "plan_t" in data and "plan_waypoints" in data and "plan_offsets" in data:
            offsets = [*np.asarray(data["plan_offsets"], int), len(data["plan_waypoints"])]
            for k, t_plan in enumerate(np.asarray(data["plan_t"], float)):
                points = data["plan_waypoints"][offsets[k] : offsets[k + 1]]
                plans.append((int(round(t_plan * NS_PER_S)), points))
        b = self.build
        p = 0
        for i, stamp in enumerate(t_ns):
            while p < len(plans) and plans[p][0] <= stamp:
                yield (
                    plans[p][0],
                    f"{name}/plan",
                    M.PATH,
                    b.path(plans[p][1], plans[p][0], frames.world),
                )
                p += 1
            stamp = int(stamp)
            yield (
                stamp,
                f"{name}/odometry",
                M.ODOMETRY,
                b.odometry(stamp, frames.world, robot, xyz[i], q[i], float(v[i]), float(w[i])),
            )
            yield stamp, "/tf", M.TF, b.tf([b.transform(stamp, frames.world, robot, xyz[i], q[i])])
        for stamp, points in plans[p:]:
            yield stamp, f"{name}/plan", M.PATH, b.path(points, stamp, frames.world)

    def folder(self, run: ExportFolder, name: str, frames: _Frames) -> Iterator[Item]:
        """Every message of one folder (module docstring), on topics ``/gpnav/<name>/...``."""
        topic = f"/gpnav/{name}"
        plan_files = dict(run.plans)
        stamps: Counter[int] = Counter()
        for index, f in run.frames.items():
            items = list(self.frame(f, topic, frames))
            stamps[items[0][0]] += 1
            yield from items
            if index in plan_files:
                plan = plan_files.pop(index)
                yield from self.plan(plan, f"{topic}/plan", frames, run.frames, index, items[0][0])
        shared = sum(n for n in stamps.values() if n > 1)
        if shared:
            self.notes.append(
                f"{run.path}: {shared} frames share a stamp with another (e.g. PCD input, which "
                "has none); a viewer shows only one frame per stamp"
            )
        for index, plan in plan_files.items():  # per-frame plans whose frames are elsewhere
            yield from self.plan(plan, f"{topic}/plan", frames, run.frames, index)
        if run.mosaic is not None:
            yield from self.mosaic(run.mosaic, topic, frames)
        if run.plan is not None:
            yield from self.plan(run.plan, f"{topic}/plan", frames, run.frames)
        for trial, f in run.trajectories.items():
            yield from self.trial(f, topic, frames, trial)


def _latched_qos() -> list[Any]:
    """Reliable, transient local, depth 1: how a map server offers a map, so that a late
    subscriber (RViz's Map display, which asks for transient local) still gets it on replay."""
    from rosbags.interfaces import (
        Qos,
        QosDurability,
        QosHistory,
        QosLiveliness,
        QosReliability,
        QosTime,
    )

    unset = QosTime(0, 0)  # rmw's "unspecified": the default (infinite) deadline and lifespan
    return [
        Qos(
            QosHistory.KEEP_LAST,
            1,
            QosReliability.RELIABLE,
            QosDurability.TRANSIENT_LOCAL,
            unset,
            unset,
            QosLiveliness.AUTOMATIC,
            unset,
            False,
        )
    ]


LATCHED = (M.GRID_MAP, M.FOXGLOVE_GRID, M.OCCUPANCY_GRID)


def _prepare_out(out: Path) -> None:
    """Refuse an output that is a file or a folder holding something other than a bag."""
    if out.is_file():
        raise OutputError("is a file, not a bag folder", out)
    if out.is_dir() and any(out.iterdir()) and not (out / "metadata.yaml").is_file():
        raise OutputError("is a non-empty folder that holds no bag; choose another --out", out)


def export_bag(
    runs: list[ExportFolder],
    out_dir: str | Path,
    frame_id: str = "gpnav_map",
    world_frame: str = "world",
) -> ExportResult:
    """Write every folder of ``runs`` into the ROS2 MCAP bag folder ``out_dir`` (module
    docstring); a bag already at ``out_dir`` is replaced.

    ``InputError`` for no folder, an empty one or a bad frame id; ``OutputError`` when
    ``out_dir`` cannot be written."""
    from rosbags.rosbag2 import StoragePlugin, Writer

    if not runs:
        raise InputError("no folder to export")
    for run in runs:
        if run.empty:
            raise InputError("nothing to export", run.path)
    for name in (frame_id, world_frame):
        if not name or name.startswith("/"):
            raise InputError(f"frame ids must be non-empty and relative, got {name!r}")
    out = Path(out_dir)
    _prepare_out(out)
    store = M.typestore()
    exporter = _Exporter(store, world_frame, frame_id)
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", dir=out.parent))
    except OSError as exc:
        raise OutputError(f"cannot write here ({exc.strerror or exc})", out) from None
    target = tmp / out.name
    counts: Counter[str] = Counter()
    try:
        with Writer(target, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
            connections: dict[str, Any] = {}
            for run, name in zip(runs, run_names([r.path for r in runs]), strict=True):
                prefix = "" if len(runs) == 1 else f"{name}/"
                frames = _Frames(world_frame, prefix, frame_id)
                for stamp, topic, msgtype, msg in exporter.folder(run, name, frames):
                    if topic not in connections:
                        connections[topic] = writer.add_connection(
                            topic,
                            msgtype,
                            typestore=store,
                            offered_qos_profiles=_latched_qos() if msgtype in LATCHED else (),
                        )
                    writer.write(connections[topic], stamp, store.serialize_cdr(msg, msgtype))
                    counts[topic] += 1
        if out.is_dir():
            shutil.rmtree(out)
        os.replace(target, out)
    except OSError as exc:
        raise OutputError(f"cannot write the bag ({exc.strerror or exc})", out) from None
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    mcap = next(out.glob("*.mcap"))
    return ExportResult(out, mcap, dict(counts), [r.path for r in runs], exporter.notes)
