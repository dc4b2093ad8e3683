"""Writers for scans: ROS1 / ROS2 sqlite3 / ROS2 MCAP bags (rosbags), PCD (Open3D), NPZ.

Bags hold the clouds as sensor_msgs/PointCloud2 in the Velodyne layout (or another
``CloudLayout``), and the attitude of every scan that has one as sensor_msgs/Imu (orientation,
or only gravity in ``linear_acceleration`` with ``orientation_covariance[0] = -1``), as
nav_msgs/Odometry when the position is known, and as tf (fixed frame -> cloud frame) if asked.
Every file is written beside its target and moved into place when complete.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np

from gpnav.atomic import atomic_path, write_npz
from gpnav.ingest.attitude import GRAVITY_MPS2
from gpnav.ingest.pointcloud2 import VELODYNE_LAYOUT, CloudLayout, encode_pointcloud2
from gpnav.ingest.scan import Scan

BAG_KINDS = ("ros1", "ros2-sqlite", "mcap")
PCD_ENCODINGS = ("ascii", "binary", "binary_compressed")


def _typestore(kind: str) -> Any:
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    if kind == "ros1":
        store = get_typestore(Stores.ROS1_NOETIC)
        store.register(
            get_types_from_msg(
                "geometry_msgs/TransformStamped[] transforms", "tf2_msgs/msg/TFMessage"
            )
        )
        return store
    return get_typestore(Stores.ROS2_HUMBLE)


def _quat_xyzw(scan: Scan) -> np.ndarray:
    from scipy.spatial.transform import Rotation

    rpy = [scan.roll, scan.pitch, scan.yaw or 0.0]
    return Rotation.from_euler("ZYX", rpy[::-1]).as_quat()


class _Messages:
    """Builders of the few message types gpnav writes, for one typestore."""

    def __init__(self, store: Any, ros1: bool) -> None:
        self.t = store.types
        self.ros1 = ros1

    def header(self, stamp_ns: int, frame_id: str) -> Any:
        time = self.t["builtin_interfaces/msg/Time"](
            sec=int(stamp_ns // 1_000_000_000), nanosec=int(stamp_ns % 1_000_000_000)
        )
        kwargs = {"seq": 0} if self.ros1 else {}
        return self.t["std_msgs/msg/Header"](stamp=time, frame_id=frame_id, **kwargs)

    def quaternion(self, q: np.ndarray) -> Any:
        return self.t["geometry_msgs/msg/Quaternion"](x=q[0], y=q[1], z=q[2], w=q[3])

    def vector3(self, v: np.ndarray) -> Any:
        return self.t["geometry_msgs/msg/Vector3"](x=v[0], y=v[1], z=v[2])

    def cloud(self, scan: Scan, frame_id: str, layout: CloudLayout) -> Any:
        c = encode_pointcloud2(scan.points, layout)
        field = self.t["sensor_msgs/msg/PointField"]
        return self.t["sensor_msgs/msg/PointCloud2"](
            header=self.header(scan.stamp_ns, frame_id),
            height=c.height,
            width=c.width,
            fields=[
                field(name=f.name, offset=f.offset, datatype=f.datatype, count=f.count)
                for f in c.fields
            ],
            is_bigendian=c.is_bigendian,
            point_step=c.point_step,
            row_step=c.row_step,
            data=c.data,
            is_dense=c.is_dense,
        )

    def imu(self, scan: Scan, frame_id: str, gravity_only: bool) -> Any:
        from scipy.spatial.transform import Rotation

        q = _quat_xyzw(scan)
        cov = np.zeros(9)
        accel = Rotation.from_quat(q).inv().apply([0.0, 0.0, GRAVITY_MPS2])
        if gravity_only:
            cov[0] = -1.0
            q = np.array([0.0, 0.0, 0.0, 1.0])
        return self.t["sensor_msgs/msg/Imu"](
            header=self.header(scan.stamp_ns, frame_id),
            orientation=self.quaternion(q),
            orientation_covariance=cov,
            angular_velocity=self.vector3(np.zeros(3)),
            angular_velocity_covariance=np.zeros(9),
            linear_acceleration=self.vector3(accel),
            linear_acceleration_covariance=np.zeros(9),
        )

    def odometry(self, scan: Scan, fixed_frame: str, frame_id: str) -> Any:
        t = self.t
        pose = t["geometry_msgs/msg/Pose"](
            position=t["geometry_msgs/msg/Point"](*np.asarray(scan.position, float)[:3]),
            orientation=self.quaternion(_quat_xyzw(scan)),
        )
        twist = t["geometry_msgs/msg/Twist"](
            linear=self.vector3(np.zeros(3)), angular=self.vector3(np.zeros(3))
        )
        return t["nav_msgs/msg/Odometry"](
            header=self.header(scan.stamp_ns, fixed_frame),
            child_frame_id=frame_id,
            pose=t["geometry_msgs/msg/PoseWithCovariance"](pose=pose, covariance=np.zeros(36)),
            twist=t["geometry_msgs/msg/TwistWithCovariance"](twist=twist, covariance=np.zeros(36)),
        )

    def tf(self, scan: Scan, fixed_frame: str, frame_id: str) -> Any:
        t = self.t
        position = np.zeros(3) if scan.position is None else np.asarray(scan.position, float)[:3]
        transform = t["geometry_msgs/msg/Transform"](
            translation=self.vector3(position), rotation=self.quaternion(_quat_xyzw(scan))
        )
        stamped = t["geometry_msgs/msg/TransformStamped"](
            header=self.header(scan.stamp_ns, fixed_frame),
            child_frame_id=frame_id,
            transform=transform,
        )
        return t["tf2_msgs/msg/TFMessage"](transforms=[stamped])


class BagWriter:
    """A bag of ``kind`` (one of ``BAG_KINDS``) at ``path``, written message by message:
    ``build`` makes the messages, ``put`` writes one and adds its topic's connection on the
    topic's first message. ``compress``: zstd storage compression (ROS2 only). A context
    manager, as rosbags' writers are."""

    def __init__(self, path: Path, kind: str, compress: bool = False) -> None:
        from rosbags.rosbag1 import Writer as Writer1
        from rosbags.rosbag2 import CompressionFormat, CompressionMode, StoragePlugin
        from rosbags.rosbag2 import Writer as Writer2

        ros1 = kind == "ros1"
        self._store = _typestore(kind)
        self.build = _Messages(self._store, ros1=ros1)
        self._serialize = self._store.serialize_ros1 if ros1 else self._store.serialize_cdr
        if ros1:
            self._writer: Any = Writer1(path)
        else:
            plugin = StoragePlugin.MCAP if kind == "mcap" else StoragePlugin.SQLITE3
            self._writer = Writer2(path, version=9, storage_plugin=plugin)
            if compress:
                mode = CompressionMode.STORAGE if kind == "mcap" else CompressionMode.MESSAGE
                self._writer.set_compression(mode, CompressionFormat.ZSTD)
        self._connections: dict[str, Any] = {}

    def __enter__(self) -> BagWriter:
        self._writer.__enter__()
        return self

    def __exit__(self, *exc_info: Any) -> None:
        self._writer.__exit__(*exc_info)

    def put(self, topic: str, msgtype: str, msg: Any, stamp_ns: int) -> None:
        """Write ``msg`` (of ``msgtype``) on ``topic`` at ``stamp_ns``."""
        if topic not in self._connections:
            self._connections[topic] = self._writer.add_connection(
                topic, msgtype, typestore=self._store
            )
        self._writer.write(self._connections[topic], stamp_ns, self._serialize(msg, msgtype))


def write_bag(
    path: str | Path,
    scans: Iterable[Scan],
    kind: str = "ros1",
    cloud_topic: str = "/velodyne_points",
    imu_topic: str | None = "/imu/data",
    odom_topic: str | None = "/odom",
    tf: bool = False,
    imu_gravity_only: bool = False,
    frame_id: str = "velodyne",
    fixed_frame: str = "odom",
    layout: CloudLayout = VELODYNE_LAYOUT,
    compress: bool = False,
) -> Path:
    """Write ``scans`` as a bag: ``kind`` ``"ros1"`` (a ``.bag`` file), ``"ros2-sqlite"`` or
    ``"mcap"`` (a ROS2 bag folder). Attitude messages share each cloud's stamp; Odometry and tf
    are written only for scans with a known position (tf: with attitude). ``compress``: zstd
    storage compression (ROS2 only; MCAP compresses its chunks). Returns ``path``."""
    if kind not in BAG_KINDS:
        raise ValueError(f"bag kind must be one of {BAG_KINDS}, got {kind!r}")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{path.name}.", dir=path.parent))
    target = tmp / path.name
    try:
        with BagWriter(target, kind, compress) as bag:
            build = bag.build
            for scan in scans:
                stamp = int(scan.stamp_ns)
                if scan.has_attitude:
                    if imu_topic:
                        msg = build.imu(scan, frame_id, imu_gravity_only)
                        bag.put(imu_topic, "sensor_msgs/msg/Imu", msg, stamp)
                    if odom_topic and scan.position is not None:
                        msg = build.odometry(scan, fixed_frame, frame_id)
                        bag.put(odom_topic, "nav_msgs/msg/Odometry", msg, stamp)
                    if tf:
                        msg = build.tf(scan, fixed_frame, frame_id)
                        bag.put("/tf", "tf2_msgs/msg/TFMessage", msg, stamp)
                cloud = build.cloud(scan, frame_id, layout)
                bag.put(cloud_topic, "sensor_msgs/msg/PointCloud2", cloud, stamp)
        if path.is_dir():
            shutil.rmtree(path)
        os.replace(target, path)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return path


def write_pcd(path: str | Path, scan: Scan, encoding: str = "binary_compressed") -> Path:
    """Write one scan as PCD (float32 x, y, z) with its pose in the VIEWPOINT header line."""
    import open3d as o3d

    if encoding not in PCD_ENCODINGS:
        raise ValueError(f"PCD encoding must be one of {PCD_ENCODINGS}, got {encoding!r}")
    path = Path(path)
    cloud = o3d.t.geometry.PointCloud(
        o3d.core.Tensor(np.ascontiguousarray(scan.points, dtype=np.float32))
    )
    with atomic_path(path) as tmp:
        o3d.t.io.write_point_cloud(
            str(tmp),
            cloud,
            write_ascii=encoding == "ascii",
            compressed=encoding == "binary_compressed",
        )
        if scan.has_attitude:
            q = _quat_xyzw(scan)
            t = np.zeros(3) if scan.position is None else np.asarray(scan.position, float)[:3]
            numbers = [*t, q[3], q[0], q[1], q[2]]
            viewpoint = ("VIEWPOINT " + " ".join(repr(float(v)) for v in numbers)).encode()
            data = tmp.read_bytes()
            head, sep, body = data.partition(b"\nDATA ")
            lines = [viewpoint if ln.startswith(b"VIEWPOINT") else ln for ln in head.split(b"\n")]
            tmp.write_bytes(b"\n".join(lines) + sep + body)
    return path


def write_npz_scan(path: str | Path, scan: Scan) -> Path:
    """Write one scan in the NPZ schema of ``gpnav.ingest.files``."""
    arrays: dict[str, Any] = {
        "points": np.asarray(scan.points, dtype=np.float64),
        "stamp_ns": np.int64(scan.stamp_ns),
    }
    for key in ("roll", "pitch", "yaw"):
        if getattr(scan, key) is not None:
            arrays[key] = np.float64(getattr(scan, key))
    if scan.position is not None:
        arrays["position"] = np.asarray(scan.position, dtype=np.float64)[:3]
    if scan.frame_id:
        arrays["frame_id"] = np.array(scan.frame_id)
    write_npz(path, **arrays)
    return Path(path)
