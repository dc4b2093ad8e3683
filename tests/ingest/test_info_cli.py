"""`gpnav info` through the real CLI: sample inputs, and every bad input -> one line, exit 2."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from gpnav.ingest.scan import Scan
from gpnav.ingest.writers import write_bag, write_npz_scan
from gpnav_cli.main import app

SAMPLE = Path(__file__).resolve().parents[2] / "data" / "sample"


def _run(*args: str):
    return CliRunner().invoke(app, ["info", *map(str, args)])


def _scan(points: np.ndarray | None = None) -> Scan:
    pts = np.random.default_rng(0).uniform(-5, 5, (30, 3)) if points is None else points
    return Scan(pts.astype(np.float32).astype(np.float64), 1_000_000_000, "velodyne", 0.1, 0.2, 0.0)


def _one_line_error(result, *needles: str) -> None:
    assert result.exit_code == 2, result.output
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith("gpnav: error: ")
    for needle in needles:
        assert needle in lines[0]
    assert "Traceback" not in result.output


@pytest.mark.parametrize("name", ["sample.bag", "sample_mcap", "pcd", "npz"])
def test_info_on_the_sample_data(name):
    result = _run(SAMPLE / name)
    assert result.exit_code == 0, result.output
    assert "4 frames" in result.stdout
    assert "points over 4 frames" in result.stdout
    if name == "sample.bag":
        assert "/velodyne_points" in result.stdout and "imu:/imu/data" in result.stdout
    if name == "sample_mcap":
        assert "tf:odom->velodyne" in result.stdout


def test_missing_file_and_unknown_format(tmp_path):
    _one_line_error(_run(tmp_path / "nope.bag"), "nope.bag", "no such file")
    (tmp_path / "scan.xyz").write_bytes(b"LASF")
    _one_line_error(_run(tmp_path / "scan.xyz"), "scan.xyz", "unknown format")
    (tmp_path / "scan.las").write_bytes(b"LASF")  # a terrain: laspy's reason, in one line
    _one_line_error(_run(tmp_path / "scan.las"), "scan.las", "cannot read LAS/LAZ")
    (tmp_path / "empty").mkdir()
    _one_line_error(_run(tmp_path / "empty"), "empty", "neither a ROS2 bag")


@pytest.mark.parametrize(
    "kind,name,suffix",
    [("ros1", "t.bag", ".bag"), ("ros2-sqlite", "t_db3", ".db3"), ("mcap", "t_mcap", ".mcap")],
)
def test_corrupt_or_truncated_bag(tmp_path, kind, name, suffix):
    path = write_bag(tmp_path / name, [_scan() for _ in range(3)], kind=kind)
    storage = path if path.is_file() else next(path.glob("*" + suffix))
    data = storage.read_bytes()
    storage.write_bytes(data[: len(data) // 2])
    _one_line_error(_run(path), "cannot read")
    garbage = tmp_path / ("garbage" + suffix)
    garbage.write_bytes(b"\x00not a bag at all" * 10)
    _one_line_error(_run(garbage), "garbage", "cannot read")


def test_no_pointcloud2_topic(tmp_path):
    from rosbags.rosbag1 import Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS1_NOETIC)
    msgtype = "std_msgs/msg/String"
    path = tmp_path / "chat.bag"
    with Writer(path) as w:
        conn = w.add_connection("/chatter", msgtype, typestore=store)
        msg = store.types[msgtype](data="hello")
        w.write(conn, 1, store.serialize_ros1(msg, msgtype))
    _one_line_error(_run(path), "chat.bag", "no sensor_msgs/PointCloud2 topic")


def test_several_and_unknown_topics(tmp_path):
    both = write_bag(tmp_path / "one.bag", [_scan()], cloud_topic="/front/points", imu_topic=None)
    # Copy the cloud onto a second topic with the real rosbags reader and writer.
    from rosbags.highlevel import AnyReader
    from rosbags.rosbag1 import Writer
    from rosbags.typesys import Stores, get_typestore

    two = tmp_path / "two.bag"
    store = get_typestore(Stores.ROS1_NOETIC)
    with AnyReader([both], default_typestore=store) as reader, Writer(two) as w:
        for topic in ("/front/points", "/rear/points"):
            conn = w.add_connection(topic, "sensor_msgs/msg/PointCloud2", typestore=store)
            for _, t, raw in reader.messages():
                w.write(conn, t, raw)
    _one_line_error(_run(two), "two.bag", "--topic", "/front/points", "/rear/points")
    ok = _run(two, "--topic", "/rear/points")
    assert ok.exit_code == 0, ok.output
    _one_line_error(_run(two, "--topic", "/lidar"), "unknown topic '/lidar'", "/front/points")


def test_cloud_with_no_finite_point(tmp_path):
    nan = np.full((20, 3), np.nan)
    nan[::2, 0] = np.inf
    path = write_bag(tmp_path / "nan_mcap", [_scan(), _scan(nan)], kind="mcap")
    _one_line_error(_run(path), "nan_mcap", "frame 1", "no finite point")
    write_npz_scan(tmp_path / "nan.npz", _scan(nan))
    _one_line_error(_run(tmp_path / "nan.npz"), "nan.npz", "no finite point")
