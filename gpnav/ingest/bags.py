"""ROS1 and ROS2 bags through rosbags' AnyReader: one PointCloud2 topic and its attitude.

ROS1 bags carry their message definitions; ROS2 sqlite3 bags from Foxy/Humble carry none, so the
reader gets a default typestore (ROS2 Humble). Attitude is chosen as ``AttitudeOptions`` says;
automatically: tf when a chain with a moving edge reaches the cloud's frame, else the first Imu
topic, else the first Odometry topic, else none.
"""

from __future__ import annotations

import sqlite3
import struct
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np

from gpnav.errors import InputError, first_line
from gpnav.ingest.attitude import (
    AttitudeOptions,
    AttitudeTrack,
    TfEdge,
    chain_to,
    compose_chain,
    first_bad_quaternion,
    quat_from_gravity,
    rpy_from_rotation,
)
from gpnav.ingest.mcap import check_mcap
from gpnav.ingest.pointcloud2 import decode_xyz
from gpnav.ingest.scan import Scan
from gpnav.ingest.scan_source import ScanSource, wanted

POINTCLOUD2 = "sensor_msgs/msg/PointCloud2"
IMU = "sensor_msgs/msg/Imu"
ODOMETRY = "nav_msgs/msg/Odometry"
TFMESSAGE = "tf2_msgs/msg/TFMessage"


def _stamp_ns(msg: Any, fallback: int) -> int:
    stamp = msg.header.stamp
    ns = int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)
    return ns if ns > 0 else int(fallback)


def _read_errors() -> tuple[type[BaseException], ...]:
    """What rosbags and the libraries under it raise on a damaged bag: its own errors, apsw's and
    sqlite3's (a damaged page), zstd's (a broken chunk), and the struct, index and decoding
    errors of a message cut short or garbled."""
    import apsw
    from rosbags.highlevel import AnyReaderError
    from rosbags.rosbag1 import ReaderError as Reader1Error
    from rosbags.rosbag2 import ReaderError as Reader2Error
    from rosbags.serde import SerdeError

    try:
        from compression.zstd import ZstdError  # Python >= 3.14, as rosbags imports it
    except ImportError:
        from backports.zstd import ZstdError

    return (
        AnyReaderError,
        Reader1Error,
        Reader2Error,
        SerdeError,
        apsw.Error,
        ZstdError,
        sqlite3.Error,
        struct.error,
        OverflowError,  # a damaged length inside an MCAP chunk, seeked past (nothing allocated)
        OSError,
        EOFError,
        ValueError,
        KeyError,
        IndexError,
        AssertionError,
    )


class BagSource(ScanSource):
    """The clouds of one PointCloud2 topic of a bag, with attitude matched by stamp."""

    def __init__(self, path: Path, kind: str, topic: str | None, options: AttitudeOptions) -> None:
        self.path = path
        self.kind = kind
        self.options = options
        for storage in _storage_files(path, ".mcap"):
            check_mcap(storage)  # rosbags allocates what a damaged record declares
        for storage in _storage_files(path, ".db3"):
            _check_db3(storage)
        with self._reader() as reader:
            try:
                self.topics = {
                    name: (info.msgtype or "?", int(info.msgcount))
                    for name, info in sorted(reader.topics.items())
                }
                self.cloud_topic = self._pick_cloud_topic(topic)
                self.count = self.topics[self.cloud_topic][1]
                self.frame_id = self._first_frame_id(reader)
                self.track, self.attitude_source = self._attitude(reader)
                self.attitude_topics = self._attitude_topics()
                self.position_track, self.position_source = self._position(reader)
            except _read_errors() as exc:
                raise InputError(f"cannot read bag ({first_line(exc, True)})", path) from None

    @contextmanager
    def _reader(self) -> Iterator[Any]:
        from rosbags.highlevel import AnyReader
        from rosbags.typesys import Stores, get_typestore

        store = Stores.ROS1_NOETIC if self.kind == "ros1" else Stores.ROS2_HUMBLE
        try:
            reader = AnyReader([self.path], default_typestore=get_typestore(store))
            reader.open()
        except _read_errors() as exc:
            raise InputError(
                f"cannot read bag, corrupt or truncated ({first_line(exc, True)})", self.path
            ) from None
        try:
            yield reader
        finally:
            reader.close()

    def _of_type(self, msgtype: str) -> list[str]:
        return [t for t, (ty, _) in self.topics.items() if ty == msgtype]

    def _pick_cloud_topic(self, topic: str | None) -> str:
        clouds = self._of_type(POINTCLOUD2)
        if topic is not None:
            if topic not in self.topics:
                raise InputError(
                    f"unknown topic {topic!r} (PointCloud2 topics: {', '.join(clouds) or 'none'})",
                    self.path,
                )
            if topic not in clouds:
                raise InputError(
                    f"topic {topic!r} is {self.topics[topic][0]}, not PointCloud2", self.path
                )
            return topic
        if not clouds:
            raise InputError("bag has no sensor_msgs/PointCloud2 topic", self.path)
        if len(clouds) > 1:
            raise InputError(
                f"bag has {len(clouds)} PointCloud2 topics, choose one with --topic: "
                + ", ".join(clouds),
                self.path,
            )
        return clouds[0]

    def _messages(self, reader: Any, topics: list[str]) -> Iterator[tuple[str, int, Any]]:
        connections = [c for c in reader.connections if c.topic in topics]
        for connection, timestamp, raw in reader.messages(connections=connections):
            yield connection.topic, timestamp, reader.deserialize(raw, connection.msgtype)

    def _first_frame_id(self, reader: Any) -> str:
        for _, _, msg in self._messages(reader, [self.cloud_topic]):
            return str(msg.header.frame_id).lstrip("/")
        return ""

    # -- attitude ------------------------------------------------------------------------------

    def _named(self, topic: str, msgtype: str, what: str) -> str:
        if topic not in self.topics:
            raise InputError(f"unknown {what} topic {topic!r}", self.path)
        if self.topics[topic][0] != msgtype:
            raise InputError(
                f"topic {topic!r} is {self.topics[topic][0]}, not {msgtype}", self.path
            )
        return topic

    def _attitude(self, reader: Any) -> tuple[AttitudeTrack | None, str]:
        o = self.options
        source = o.source
        if source not in ("auto", "imu", "odometry", "tf", "none"):
            raise InputError(f"unknown attitude source {source!r}", self.path)
        if source == "none":
            return None, "none"
        if o.imu_topic or source == "imu":
            topic = o.imu_topic or self._first(IMU, "Imu")
            return self._imu_track(reader, self._named(topic, IMU, "Imu"))
        if o.odometry_topic or source == "odometry":
            topic = o.odometry_topic or self._first(ODOMETRY, "Odometry")
            return self._odometry_track(reader, self._named(topic, ODOMETRY, "Odometry"))
        tf_topics = [t for t in ("/tf", "/tf_static", "tf", "tf_static") if t in self.topics]
        if o.fixed_frame or source == "tf":
            if not tf_topics:
                raise InputError("bag has no /tf or /tf_static topic", self.path)
            try:
                return self._tf_track(reader, tf_topics, require_moving=False)
            except KeyError as exc:
                raise InputError(str(exc.args[0]), self.path) from None
        if o.use_tf and tf_topics:
            try:
                return self._tf_track(reader, tf_topics, require_moving=True)
            except KeyError:
                pass
        if self._of_type(IMU):
            return self._imu_track(reader, self._of_type(IMU)[0])
        if self._of_type(ODOMETRY):
            return self._odometry_track(reader, self._of_type(ODOMETRY)[0])
        return None, "none"

    def _position(self, reader: Any) -> tuple[AttitudeTrack | None, str]:
        """Where positions come from: the attitude track when it has them, else Odometry."""
        if self.track is not None and self.track.positions is not None:
            return self.track, self.attitude_source
        topic = self.options.odometry_topic or next(iter(self._of_type(ODOMETRY)), None)
        if self.attitude_source == "none" or topic is None:
            return None, "none"
        track, source = self._odometry_track(reader, self._named(topic, ODOMETRY, "Odometry"))
        return track, source

    def _attitude_topics(self) -> list[str]:
        kind, _, rest = self.attitude_source.partition(":")
        if kind == "tf":
            return [t for t in self.topics if t.lstrip("/") in ("tf", "tf_static")]
        return [rest] if rest else []

    def _first(self, msgtype: str, what: str) -> str:
        found = self._of_type(msgtype)
        if not found:
            raise InputError(f"bag has no {what} topic", self.path)
        return found[0]

    def _imu_track(self, reader: Any, topic: str) -> tuple[AttitudeTrack, str]:
        stamps, quats, accels, gravity = [], [], [], []
        for _, t, msg in self._messages(reader, [topic]):
            stamps.append(_stamp_ns(msg, t))
            q = msg.orientation
            quats.append((q.x, q.y, q.z, q.w))
            a = msg.linear_acceleration
            accels.append((a.x, a.y, a.z))
            gravity.append(msg.orientation_covariance[0] == -1)
        if not stamps:
            raise InputError(f"Imu topic {topic!r} has no message", self.path)
        if all(gravity):
            a = np.asarray(accels, dtype=np.float64)
            bad = ~(np.isfinite(a).all(axis=1) & (np.linalg.norm(a, axis=1) > 0))
            if bad.any():
                raise InputError(
                    f"Imu topic {topic!r}, message {int(np.argmax(bad))}: linear_acceleration "
                    f"{a[np.argmax(bad)].tolist()} gives no gravity direction",
                    self.path,
                )
            track = AttitudeTrack.from_samples(
                np.asarray(stamps), quat_from_gravity(a), None, False
            )
            return track, f"imu-gravity:{topic}"
        q = np.asarray(quats, dtype=np.float64)
        ok = ~np.asarray(gravity)
        self._check_quaternions(q, ok, f"Imu topic {topic!r}")
        return AttitudeTrack.from_samples(np.asarray(stamps)[ok], q[ok]), f"imu:{topic}"

    def _check_quaternions(self, quats: np.ndarray, used: np.ndarray | None, what: str) -> None:
        """InputError naming the first message whose quaternion is not a rotation."""
        q = quats if used is None else np.where(used[:, None], quats, [0.0, 0.0, 0.0, 1.0])
        bad = first_bad_quaternion(q)
        if bad is not None:
            raise InputError(
                f"{what}, message {bad}: quaternion (x, y, z, w) {quats[bad].tolist()} is not "
                "finite and of unit norm",
                self.path,
            )

    def _check_finite(self, values: np.ndarray, what: str) -> None:
        bad = ~np.isfinite(values).all(axis=1)
        if bad.any():
            i = int(np.argmax(bad))
            raise InputError(f"{what}, message {i}: {values[i].tolist()} is not finite", self.path)

    def _odometry_track(self, reader: Any, topic: str) -> tuple[AttitudeTrack, str]:
        stamps, quats, positions = [], [], []
        for _, t, msg in self._messages(reader, [topic]):
            stamps.append(_stamp_ns(msg, t))
            pose = msg.pose.pose
            quats.append(
                (pose.orientation.x, pose.orientation.y, pose.orientation.z, pose.orientation.w)
            )
            positions.append((pose.position.x, pose.position.y, pose.position.z))
        if not stamps:
            raise InputError(f"Odometry topic {topic!r} has no message", self.path)
        q, p = np.asarray(quats, dtype=np.float64), np.asarray(positions, dtype=np.float64)
        self._check_quaternions(q, None, f"Odometry topic {topic!r}")
        self._check_finite(p, f"Odometry topic {topic!r} position")
        track = AttitudeTrack.from_samples(np.asarray(stamps), q, p)
        return track, f"odometry:{topic}"

    def _tf_track(
        self, reader: Any, tf_topics: list[str], require_moving: bool
    ) -> tuple[AttitudeTrack, str]:
        edges: dict[str, TfEdge] = {}
        for topic, t, msg in self._messages(reader, tf_topics):
            static = topic.endswith("tf_static")
            for tr in msg.transforms:
                child = str(tr.child_frame_id).lstrip("/")
                parent = str(tr.header.frame_id).lstrip("/")
                edge = edges.setdefault(child, TfEdge(parent, child, [], [], [], static))
                if edge.parent != parent:
                    continue  # a frame has one parent in tf; later contradicting ones are ignored
                r, p = tr.transform.rotation, tr.transform.translation
                edge.stamps_ns.append(_stamp_ns(tr, t) if not static else 0)
                edge.quat_xyzw.append(np.array([r.x, r.y, r.z, r.w]))
                edge.translation.append(np.array([p.x, p.y, p.z]))
        for edge in edges.values():
            what = f"tf {edge.parent}->{edge.child}"
            self._check_quaternions(np.asarray(edge.quat_xyzw).reshape(-1, 4), None, what)
            self._check_finite(np.asarray(edge.translation).reshape(-1, 3), what + " translation")
        chain = chain_to(edges, self.frame_id, self.options.fixed_frame)
        if require_moving and all(e.static for e in chain):
            raise KeyError("tf chain to the cloud frame is static only")
        return compose_chain(chain), f"tf:{chain[0].parent}->{self.frame_id}"

    # -- scans ---------------------------------------------------------------------------------

    def scans(self, frames: range | None = None) -> Iterator[Scan]:
        last = None if frames is None or frames.step < 0 else frames.stop
        with self._reader() as reader:
            connections = [c for c in reader.connections if c.topic == self.cloud_topic]
            messages = reader.messages(connections=connections)
            index = -1
            while True:
                index += 1
                if last is not None and index >= last:
                    return
                try:
                    item = next(messages, None)
                    if item is None:
                        return
                    if not wanted(index, frames):
                        continue
                    connection, timestamp, raw = item
                    msg = reader.deserialize(raw, connection.msgtype)
                    points = decode_xyz(msg)
                except _read_errors() as exc:
                    raise InputError(
                        f"cannot read frame {index} of {self.cloud_topic} "
                        f"({first_line(exc, True)})",
                        self.path,
                    ) from None
                yield self._scan(points, _stamp_ns(msg, timestamp), msg, index)

    def _scan(self, points: np.ndarray, stamp_ns: int, msg: Any, index: int) -> Scan:
        scan = Scan(
            points=points,
            stamp_ns=stamp_ns,
            frame_id=str(msg.header.frame_id).lstrip("/"),
            index=index,
            source=str(self.path),
        )
        if self.track is not None:
            rot, pos = self.track.at(np.array([stamp_ns]))
            roll, pitch, yaw = rpy_from_rotation(rot)[0]
            scan.roll, scan.pitch = float(roll), float(pitch)
            scan.yaw = float(yaw) if self.track.yaw_known else None
        if self.position_track is not None:
            scan.position = self.position_track.at(np.array([stamp_ns]))[1][0]
        return scan

    def describe(self) -> dict[str, Any]:
        return {
            "path": str(self.path),
            "kind": self.kind,
            "frames": self.count,
            "topics": [{"name": n, "type": ty, "count": c} for n, (ty, c) in self.topics.items()],
            "cloud_topic": self.cloud_topic,
            "frame_id": self.frame_id,
            "attitude_source": self.attitude_source,
            "attitude_topics": self.attitude_topics,
            "position_source": self.position_source,
        }


def _storage_files(path: Path, suffix: str) -> list[Path]:
    return [path] if path.suffix == suffix else sorted(path.glob("*" + suffix))


_DB3_BAD_ROWS = {
    "topics": "SELECT id, name, type, serialization_format FROM topics WHERE typeof(id) != "
    "'integer' OR typeof(name) != 'text' OR typeof(type) != 'text' OR "
    "typeof(serialization_format) != 'text' LIMIT 1",
    "messages": "SELECT id FROM messages WHERE typeof(topic_id) != 'integer' OR "
    "typeof(timestamp) != 'integer' OR typeof(data) != 'blob' LIMIT 1",
}


def _check_db3(path: Path) -> None:
    """The rows rosbags trusts in a ROS2 sqlite3 bag: topics with a name, a type and a format,
    messages with an integer topic and stamp and a blob. A damaged page can turn any of them
    into NULL or a number, which rosbags then sorts or decodes (a ``TypeError`` deep inside)."""
    try:
        con = sqlite3.connect(f"file:{path}?mode=ro", uri=True)
    except sqlite3.Error as exc:
        why = first_line(exc, True)
        raise InputError(f"cannot read bag, corrupt or truncated ({why})", path) from None
    try:
        for table, query in _DB3_BAD_ROWS.items():
            row = con.execute(query).fetchone()
            if row is not None:
                raise InputError(f"cannot read bag, damaged {table} row {row!r}", path)
    except UnicodeDecodeError:
        raise InputError("cannot read bag, damaged topics table (text not UTF-8)", path) from None
    except sqlite3.Error as exc:
        why = first_line(exc, True)
        raise InputError(f"cannot read bag, corrupt or truncated ({why})", path) from None
    finally:
        con.close()
