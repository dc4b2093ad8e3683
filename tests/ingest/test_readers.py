"""Every format written with the real writers reads back the same points and attitude."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from gpnav.ingest.attitude import AttitudeOptions, AttitudeTrack, TfEdge, chain_to, compose_chain
from gpnav.ingest.pointcloud2 import OUSTER_LAYOUT
from gpnav.ingest.scan import Scan
from gpnav.ingest.sources import open_source
from gpnav.ingest.writers import write_bag, write_npz_scan, write_pcd

T0 = 1_700_000_000_000_000_000


def _scans(n: int = 3) -> list[Scan]:
    rng = np.random.default_rng(7)
    return [
        Scan(
            points=rng.uniform(-10, 10, (60 + i, 3)).astype(np.float32).astype(np.float64),
            stamp_ns=T0 + i * 100_000_000,
            frame_id="velodyne",
            roll=0.05 + 0.04 * i,
            pitch=-0.1 + 0.07 * i,
            yaw=0.3 + 0.2 * i,
            position=np.array([1.0 * i, 2.0, 0.6]),
            index=i,
        )
        for i in range(n)
    ]


def _check(read: list[Scan], written: list[Scan], yaw: bool = True, position: bool = True) -> None:
    assert [s.index for s in read] == list(range(len(written)))
    for r, w in zip(read, written, strict=True):
        assert np.array_equal(r.points, w.points)
        assert r.stamp_ns == w.stamp_ns
        assert r.roll == pytest.approx(w.roll, abs=1e-9)
        assert r.pitch == pytest.approx(w.pitch, abs=1e-9)
        if yaw:
            assert r.yaw == pytest.approx(w.yaw, abs=1e-9)
        else:
            assert r.yaw is None
        if position:
            assert np.allclose(r.position, w.position)


KINDS = [("ros1", "scans.bag"), ("ros2-sqlite", "scans_db3"), ("mcap", "scans_mcap")]


@pytest.mark.parametrize("kind,name", KINDS)
def test_bag_attitude_from_imu_gravity_odometry_and_tf(tmp_path, kind, name):
    scans = _scans()
    path = write_bag(tmp_path / name, scans, kind=kind, odom_topic=None)
    src = open_source(path)
    assert (src.count, src.attitude_source) == (3, "imu:/imu/data")
    _check(list(src.scans()), scans, position=False)

    path = write_bag(
        tmp_path / ("g_" + name), scans, kind=kind, odom_topic=None, imu_gravity_only=True
    )
    src = open_source(path)
    assert src.attitude_source == "imu-gravity:/imu/data"
    _check(list(src.scans()), scans, yaw=False, position=False)

    path = write_bag(tmp_path / ("o_" + name), scans, kind=kind, imu_topic=None, odom_topic="/odom")
    src = open_source(path)
    assert src.attitude_source == "odometry:/odom"
    _check(list(src.scans()), scans)

    path = write_bag(tmp_path / ("t_" + name), scans, kind=kind, tf=True)
    src = open_source(path)  # tf wins the automatic choice over Imu and Odometry
    assert src.attitude_source == "tf:odom->velodyne"
    _check(list(src.scans()), scans)
    named = open_source(path, attitude=AttitudeOptions(odometry_topic="/odom"))
    assert named.attitude_source == "odometry:/odom"
    none = open_source(path, attitude=AttitudeOptions(source="none"))
    assert none.attitude_source == "none" and not next(none.scans()).has_attitude


def test_bare_db3_and_mcap_files_and_frame_selection(tmp_path):
    scans = _scans(4)
    for kind, suffix in (("ros2-sqlite", ".db3"), ("mcap", ".mcap")):
        folder = write_bag(tmp_path / kind, scans, kind=kind)
        (storage,) = folder.glob("*" + suffix)
        src = open_source(storage)
        assert src.kind == "ros2-" + ("sqlite3" if suffix == ".db3" else "mcap")
        _check(list(src.scans()), scans)
        assert [s.index for s in src.scans(range(1, 3))] == [1, 2]


def test_ouster_layout_bag_reads_back(tmp_path):
    scans = _scans(2)
    path = write_bag(
        tmp_path / "ouster.bag", scans, cloud_topic="/os_cloud_node/points", layout=OUSTER_LAYOUT
    )
    src = open_source(path)
    assert src.describe()["cloud_topic"] == "/os_cloud_node/points"
    _check(list(src.scans()), scans)


@pytest.mark.parametrize("encoding", ["ascii", "binary", "binary_compressed"])
def test_pcd_reads_back_points_and_viewpoint_pose(tmp_path, encoding):
    scans = _scans(3)
    for s in scans:
        write_pcd(
            tmp_path / f"b{2 - s.index}_{encoding}.pcd", s, encoding
        )  # names reverse the order
    src = open_source(tmp_path)
    assert (src.count, src.attitude_source, src.describe()["order"]) == (3, "file", "name")
    read = list(src.scans())
    for r, w in zip(read, scans[::-1], strict=True):
        assert np.array_equal(r.points, w.points)
        assert (r.roll, r.pitch, r.yaw) == pytest.approx((w.roll, w.pitch, w.yaw), abs=1e-9)


def test_a_truncated_ascii_pcd_is_an_input_error(tmp_path):
    from gpnav.errors import InputError

    write_pcd(tmp_path / "full.pcd", _scans(1)[0], "ascii")
    lines = (tmp_path / "full.pcd").read_text().splitlines()
    (tmp_path / "cut.pcd").write_text("\n".join(lines[:-3]) + "\n")
    with pytest.raises(InputError, match="truncated PCD"):
        list(open_source(tmp_path / "cut.pcd").scans())


def test_npz_folder_and_glob_are_in_stamp_order(tmp_path):
    scans = _scans(3)
    for s in scans:
        write_npz_scan(tmp_path / f"{9 - s.index}.npz", s)  # name order is the reverse
    for path in (tmp_path, str(tmp_path / "*.npz")):
        src = open_source(path)
        assert src.describe()["order"] == "stamp"
        _check(list(src.scans()), scans)
    single = open_source(tmp_path / "9.npz")
    assert single.count == 1
    np.savez(tmp_path / "bare.npz", points=scans[0].points)
    bare = next(open_source(tmp_path / "bare.npz").scans())
    assert not bare.has_attitude and bare.stamp_ns == 0


def test_attitude_is_interpolated_between_samples():
    q = Rotation.from_euler("x", [[0.0], [0.2]]).as_quat()
    track = AttitudeTrack.from_samples(
        np.array([T0, T0 + 100]), q, np.array([[0, 0, 0], [2.0, 0, 0]])
    )
    rot, pos = track.at(np.array([T0 + 25, T0 + 200, T0 - 5]))
    assert rot.as_euler("xyz")[:, 0] == pytest.approx([0.05, 0.2, 0.0])
    assert pos[:, 0] == pytest.approx([0.5, 2.0, 0.0])


def test_tf_chain_composes_static_mount_and_moving_base():
    mount = TfEdge(
        "base_link",
        "velodyne",
        [0],
        [Rotation.from_euler("y", 0.1).as_quat()],
        [np.array([0.2, 0, 0.5])],
        True,
    )
    base_q = Rotation.from_euler("x", [[0.0], [0.3]]).as_quat()
    base = TfEdge(
        "odom",
        "base_link",
        [T0, T0 + 10],
        list(base_q),
        [np.zeros(3), np.array([1.0, 0, 0])],
        False,
    )
    edges = {"velodyne": mount, "base_link": base}
    chain = chain_to(edges, "velodyne", None)
    assert [e.parent for e in chain] == ["odom", "base_link"]
    track = compose_chain(chain)
    rot, pos = track.at(np.array([T0 + 10]))
    expect = Rotation.from_euler("x", 0.3) * Rotation.from_euler("y", 0.1)
    assert np.allclose(rot.as_matrix(), expect.as_matrix())
    assert np.allclose(pos[0], [1.0, 0, 0] + Rotation.from_euler("x", 0.3).apply([0.2, 0, 0.5]))
    with pytest.raises(KeyError, match="map"):
        chain_to(edges, "velodyne", "map")
