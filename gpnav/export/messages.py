"""ROS2 messages of gpnav's maps, plans and trajectories, built for one rosbags typestore.

rosbags' type stores hold the ROS2 core messages but not ``grid_map_msgs`` (ANYbotics' grid_map,
ROS2 branch) or ``foxglove_msgs``; their definitions are registered here from the message text
below (``get_types_from_msg``), so the MCAP writer embeds them and any reader decodes them
without ROS.

Conventions:

- ``grid_map_msgs/msg/GridMap``: the header is top-level; ``info.pose`` is the centre of the
  map; each layer is a ``std_msgs/Float32MultiArray`` holding grid_map's Eigen matrix in
  column-major order (``dim[0]`` labelled ``column_index``). grid_map's matrix has one row per
  cell along x and one column per cell along y, and its cell (0, 0) is the corner at +x, +y.
  For a gpnav H x W array ``A`` (row = y, column = x, cell (0, 0) at -x, -y), matrix element
  (i, j) is ``A[H - 1 - j, W - 1 - i]``, so the column-major data is ``A[::-1, ::-1].ravel()``.
- ``foxglove_msgs/msg/Grid``: row-major (y-major) from the cell at ``pose`` (the -x, -y corner
  of cell (0, 0)), every layer a FLOAT32 field; the field ``elevation`` turns on Foxglove's
  terrain colouring. The data is gpnav's own order.
- ``nav_msgs/msg/OccupancyGrid``: row-major from ``info.origin`` (the corner of cell (0, 0)),
  ``round(100 * tau)``, -1 where the uncertainty mask holds (sigma > sigma_crit) or unknown.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from gpnav.grid import GridGeometry

GRID_MAP_MSGS = {
    "grid_map_msgs/msg/GridMapInfo": """\
# Resolution of the grid [m/cell].
float64 resolution

# Length in x-direction [m].
float64 length_x

# Length in y-direction [m].
float64 length_y

# Pose of the grid map center in the frame defined in `header` [m].
geometry_msgs/Pose pose
""",
    "grid_map_msgs/msg/GridMap": """\
# Header (time and frame)
std_msgs/Header header

# Grid map header
GridMapInfo info

# Grid map layer names.
string[] layers

# Grid map basic layer names (optional). The basic layers
# determine which layers from `layers` need to be valid
# in order for a cell of the grid map to be valid.
string[] basic_layers

# Grid map data.
std_msgs/Float32MultiArray[] data

# Row start index (default 0).
uint16 outer_start_index

# Column start index (default 0).
uint16 inner_start_index
""",
}

FOXGLOVE_MSGS = {
    "foxglove_msgs/msg/Vector2": """\
# x component
float64 x

# y component
float64 y
""",
    "foxglove_msgs/msg/PackedElementField": """\
# Name of the field
string name

# Byte offset from start of data buffer
uint32 offset

uint8 UNKNOWN=0
uint8 UINT8=1
uint8 INT8=2
uint8 UINT16=3
uint8 INT16=4
uint8 UINT32=5
uint8 INT32=6
uint8 FLOAT32=7
uint8 FLOAT64=8

# Type of data in the field. Integers are stored using little-endian byte order.
uint8 type
""",
    "foxglove_msgs/msg/Grid": """\
# Timestamp of grid
builtin_interfaces/Time timestamp

# Frame of reference
string frame_id

# Origin of grid's corner relative to frame of reference
geometry_msgs/Pose pose

# Number of grid columns
uint32 column_count

# Size of single grid cell along x and y axes, relative to `pose`
foxglove_msgs/Vector2 cell_size

# Number of bytes between rows in `data`
uint32 row_stride

# Number of bytes between cells within a row in `data`
uint32 cell_stride

# Fields in `data`
foxglove_msgs/PackedElementField[] fields

# Grid cell data, interpreted using `fields`, in row-major (y-major) order
uint8[] data
""",
}

FLOAT32 = 7  # foxglove_msgs/PackedElementField.FLOAT32

GRID_MAP = "grid_map_msgs/msg/GridMap"
FOXGLOVE_GRID = "foxglove_msgs/msg/Grid"
OCCUPANCY_GRID = "nav_msgs/msg/OccupancyGrid"
PATH = "nav_msgs/msg/Path"
ODOMETRY = "nav_msgs/msg/Odometry"
TF = "tf2_msgs/msg/TFMessage"


def typestore() -> Any:
    """The ROS2 Humble typestore with grid_map_msgs and foxglove_msgs registered."""
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.ROS2_HUMBLE)
    types: dict[str, Any] = {}
    for name, text in (*GRID_MAP_MSGS.items(), *FOXGLOVE_MSGS.items()):
        types.update(get_types_from_msg(text, name))
    store.register(types)
    return store


def quaternion_rpy(roll: np.ndarray, pitch: np.ndarray, yaw: np.ndarray) -> np.ndarray:
    """(..., 4) quaternions (x, y, z, w) of R = Rz(yaw) Ry(pitch) Rx(roll), vectorised."""
    from scipy.spatial.transform import Rotation

    rpy = np.stack(np.broadcast_arrays(roll, pitch, yaw), axis=-1).astype(float)
    quat = Rotation.from_euler("xyz", rpy.reshape(-1, 3)).as_quat()
    return quat.reshape(*rpy.shape[:-1], 4)


def grid_map_order(layer: np.ndarray) -> np.ndarray:
    """A gpnav H x W layer as grid_map's column-major float32 data (module docstring)."""
    return np.ascontiguousarray(np.asarray(layer, dtype=np.float32)[::-1, ::-1]).ravel()


def from_grid_map_order(data: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    """Inverse of ``grid_map_order``: grid_map's column-major data back to an H x W layer."""
    return np.asarray(data, dtype=np.float32).reshape(shape)[::-1, ::-1]


def occupancy_values(traversability: np.ndarray, masked: np.ndarray) -> np.ndarray:
    """int8 H x W: round(100 tau) in 0-100, -1 where ``masked`` or tau is not finite."""
    tau = np.asarray(traversability, dtype=np.float64)
    known = np.isfinite(tau) & ~np.asarray(masked, dtype=bool)
    values = np.rint(np.clip(np.where(known, tau, 0.0), 0.0, 1.0) * 100.0)
    return np.where(known, values, -1).astype(np.int8)


class Messages:
    """Builders of the messages gpnav exports, for one typestore (``typestore()``)."""

    def __init__(self, store: Any) -> None:
        self.t = store.types

    def time(self, stamp_ns: int) -> Any:
        stamp_ns = int(stamp_ns)
        return self.t["builtin_interfaces/msg/Time"](
            sec=stamp_ns // 1_000_000_000, nanosec=stamp_ns % 1_000_000_000
        )

    def header(self, stamp_ns: int, frame_id: str) -> Any:
        return self.t["std_msgs/msg/Header"](stamp=self.time(stamp_ns), frame_id=frame_id)

    def pose(self, xyz: Any, q_xyzw: Any = (0.0, 0.0, 0.0, 1.0)) -> Any:
        t = self.t
        x, y, z = (float(v) for v in xyz)
        qx, qy, qz, qw = (float(v) for v in q_xyzw)
        return t["geometry_msgs/msg/Pose"](
            position=t["geometry_msgs/msg/Point"](x=x, y=y, z=z),
            orientation=t["geometry_msgs/msg/Quaternion"](x=qx, y=qy, z=qz, w=qw),
        )

    def vector3(self, v: Any) -> Any:
        x, y, z = (float(a) for a in v)
        return self.t["geometry_msgs/msg/Vector3"](x=x, y=y, z=z)

    def grid_map(
        self,
        layers: dict[str, np.ndarray],
        geometry: GridGeometry,
        stamp_ns: int,
        frame_id: str,
        basic_layers: tuple[str, ...] = ("elevation",),
    ) -> Any:
        """``grid_map_msgs/msg/GridMap`` of named H x W layers on ``geometry``."""
        t = self.t
        h, w = geometry.shape
        r = geometry.resolution_m
        x0, y0 = geometry.origin_xy
        centre = (x0 + (w - 1) / 2 * r, y0 + (h - 1) / 2 * r, 0.0)
        dim = t["std_msgs/msg/MultiArrayDimension"]
        layout = t["std_msgs/msg/MultiArrayLayout"](
            dim=[
                dim(label="column_index", size=h, stride=h * w),
                dim(label="row_index", size=w, stride=w),
            ],
            data_offset=0,
        )
        array = t["std_msgs/msg/Float32MultiArray"]
        return t[GRID_MAP](
            header=self.header(stamp_ns, frame_id),
            info=t["grid_map_msgs/msg/GridMapInfo"](
                resolution=float(r), length_x=w * r, length_y=h * r, pose=self.pose(centre)
            ),
            layers=list(layers),
            basic_layers=[name for name in basic_layers if name in layers],
            data=[array(layout=layout, data=grid_map_order(v)) for v in layers.values()],
            outer_start_index=0,
            inner_start_index=0,
        )

    def foxglove_grid(
        self, layers: dict[str, np.ndarray], geometry: GridGeometry, stamp_ns: int, frame_id: str
    ) -> Any:
        """``foxglove_msgs/msg/Grid`` with one FLOAT32 field a layer, in the order given."""
        t = self.t
        h, w = geometry.shape
        r = geometry.resolution_m
        x0, y0 = geometry.origin_xy
        names = list(layers)
        cell = np.stack([np.asarray(layers[n], dtype="<f4") for n in names], axis=-1)
        field = t["foxglove_msgs/msg/PackedElementField"]
        return t[FOXGLOVE_GRID](
            timestamp=self.time(stamp_ns),
            frame_id=frame_id,
            pose=self.pose((x0 - r / 2, y0 - r / 2, 0.0)),
            column_count=w,
            cell_size=t["foxglove_msgs/msg/Vector2"](x=float(r), y=float(r)),
            row_stride=w * 4 * len(names),
            cell_stride=4 * len(names),
            fields=[field(name=n, offset=4 * k, type=FLOAT32) for k, n in enumerate(names)],
            data=np.frombuffer(np.ascontiguousarray(cell).tobytes(), dtype=np.uint8),
        )

    def occupancy_grid(
        self, values: np.ndarray, geometry: GridGeometry, stamp_ns: int, frame_id: str
    ) -> Any:
        """``nav_msgs/msg/OccupancyGrid`` of int8 H x W ``values`` (``occupancy_values``)."""
        t = self.t
        h, w = geometry.shape
        r = geometry.resolution_m
        x0, y0 = geometry.origin_xy
        return t[OCCUPANCY_GRID](
            header=self.header(stamp_ns, frame_id),
            info=t["nav_msgs/msg/MapMetaData"](
                map_load_time=self.time(stamp_ns),
                resolution=float(r),
                width=w,
                height=h,
                origin=self.pose((x0 - r / 2, y0 - r / 2, 0.0)),
            ),
            data=np.ascontiguousarray(values, dtype=np.int8).ravel(),
        )

    def path(self, waypoints: np.ndarray, stamp_ns: int, frame_id: str) -> Any:
        """``nav_msgs/msg/Path`` through (K, 3) waypoints, each facing the next one."""
        t = self.t
        points = np.asarray(waypoints, dtype=np.float64).reshape(-1, 3)
        step = np.diff(points[:, :2], axis=0)
        heading = np.arctan2(step[:, 1], step[:, 0]) if len(step) else np.zeros(0)
        heading = np.concatenate([heading, heading[-1:]]) if len(heading) else np.zeros(len(points))
        q = quaternion_rpy(np.zeros(len(points)), np.zeros(len(points)), heading)
        header = self.header(stamp_ns, frame_id)
        stamped = t["geometry_msgs/msg/PoseStamped"]
        poses = [
            stamped(header=header, pose=self.pose(p, qq)) for p, qq in zip(points, q, strict=True)
        ]
        return t[PATH](header=header, poses=poses)

    def transform(self, stamp_ns: int, parent: str, child: str, xyz: Any, q_xyzw: Any) -> Any:
        """One ``geometry_msgs/msg/TransformStamped``: ``child``'s pose in ``parent``."""
        t = self.t
        qx, qy, qz, qw = (float(v) for v in q_xyzw)
        return t["geometry_msgs/msg/TransformStamped"](
            header=self.header(stamp_ns, parent),
            child_frame_id=child,
            transform=t["geometry_msgs/msg/Transform"](
                translation=self.vector3(xyz),
                rotation=t["geometry_msgs/msg/Quaternion"](x=qx, y=qy, z=qz, w=qw),
            ),
        )

    def tf(self, transforms: list[Any]) -> Any:
        return self.t[TF](transforms=transforms)

    def odometry(
        self,
        stamp_ns: int,
        parent: str,
        child: str,
        xyz: Any,
        q_xyzw: Any,
        v_mps: float,
        w_radps: float,
    ) -> Any:
        """``nav_msgs/msg/Odometry``: pose in ``parent``, twist (v along x, w about z) in
        ``child``."""
        t = self.t
        twist = t["geometry_msgs/msg/Twist"](
            linear=self.vector3((v_mps, 0.0, 0.0)), angular=self.vector3((0.0, 0.0, w_radps))
        )
        return t[ODOMETRY](
            header=self.header(stamp_ns, parent),
            child_frame_id=child,
            pose=t["geometry_msgs/msg/PoseWithCovariance"](
                pose=self.pose(xyz, q_xyzw), covariance=np.zeros(36)
            ),
            twist=t["geometry_msgs/msg/TwistWithCovariance"](twist=twist, covariance=np.zeros(36)),
        )
