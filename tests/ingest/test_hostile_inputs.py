"""Each kind of damaged or hostile input the fuzz found, built here: an InputError naming the
file and the problem, never another exception, and never an allocation of what a header says."""

from __future__ import annotations

import struct
import time
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fuzz_corpus import hostile_bag, mcap_records, npz_hostile, sample_scans

from gpnav.errors import InputError
from gpnav.ingest.files import read_npz
from gpnav.ingest.sources import open_source
from gpnav.ingest.writers import write_bag, write_npz_scan, write_pcd


def _read_all(path: Path) -> None:
    source = open_source(path)
    for _ in source.scans():
        pass


def _refused(path: Path, *needles: str) -> str:
    with pytest.raises(InputError) as info:
        _read_all(path)
    message = str(info.value)
    assert str(path) in message and "\n" not in message
    for needle in needles:
        assert needle in message, message
    return message


@pytest.fixture(scope="module")
def scans():
    return sample_scans(frames=2, points=300)


# -- bags ----------------------------------------------------------------------------------------


@pytest.mark.parametrize("length", [2**40, 2**63, 2**64 - 1])
def test_an_mcap_record_length_beyond_the_file_is_refused_before_reading(tmp_path, scans, length):
    path = write_bag(tmp_path / "b_mcap", scans, kind="mcap")
    storage = next(path.glob("*.mcap"))
    data = bytearray(storage.read_bytes())
    offset = next(off for off, op, _ in mcap_records(bytes(data)) if op == 0x03)  # a schema
    struct.pack_into("<Q", data, offset + 1, length)
    storage.write_bytes(bytes(data))
    _refused(path, "cannot read MCAP, damaged", f"declares {length:,} bytes")


def test_an_mcap_chunk_index_pointing_elsewhere_is_refused(tmp_path, scans):
    path = write_bag(tmp_path / "b_mcap", scans, kind="mcap")
    storage = next(path.glob("*.mcap"))
    data = bytearray(storage.read_bytes())
    offset = next(off for off, op, _ in mcap_records(bytes(data)) if op == 0x08)  # chunk index
    struct.pack_into("<Q", data, offset + 9 + 16, 12345)  # chunk_start_offset
    storage.write_bytes(bytes(data))
    _refused(path, "chunk index")


def test_a_broken_zstd_chunk_is_an_input_error(tmp_path, scans):
    path = write_bag(tmp_path / "z_mcap", scans, kind="mcap", compress=True)
    storage = next(path.glob("*.mcap"))
    data = bytearray(storage.read_bytes())
    offset, _, length = next(r for r in mcap_records(bytes(data)) if r[1] == 0x06)
    assert b"zstd" in data[offset : offset + 64]
    body = offset + 9 + 44 + 8  # past the chunk header ("zstd" compression) and its size
    for k in range(8):
        data[body + 10 + k] ^= 0xA5
    storage.write_bytes(bytes(data))
    _refused(path, "cannot read")


def test_an_sqlite3_bag_with_a_damaged_page_is_an_input_error(tmp_path, scans):
    path = write_bag(tmp_path / "b_db3", scans, kind="ros2-sqlite")
    storage = next(path.glob("*.db3"))
    good = storage.read_bytes()
    (page,) = struct.unpack_from(">H", good, 16)
    messages = []
    garbage = bytes((i * 37 + 11) % 256 for i in range(64))
    for start in range(page, len(good), page):  # each page's cell pointers in turn, garbled
        data = bytearray(good)
        data[start + 8 : start + 72] = garbage
        storage.write_bytes(bytes(data))
        try:
            _read_all(path)
        except InputError as exc:
            messages.append(str(exc))
    assert len(messages) >= 3, messages
    assert any("malformed" in m for m in messages), messages  # sqlite's own verdict
    assert any("damaged messages row" in m for m in messages), messages  # a NULL blob or topic
    assert all(m.startswith(str(path)) and "cannot read" in m for m in messages)


@pytest.mark.parametrize("kind", ["ros1", "mcap"])
@pytest.mark.parametrize("what", ["imu quaternion", "odometry quaternion"])
@pytest.mark.parametrize("quat", ["zero", "inf"])
def test_a_zero_norm_or_infinite_quaternion_is_an_input_error(tmp_path, scans, kind, what, quat):
    name = "q.bag" if kind == "ros1" else "q_mcap"
    path = hostile_bag(tmp_path / name, kind, scans, what, np.random.default_rng(0), quat)
    topic = "/imu/data" if what.startswith("imu") else "/odom"
    message = _refused(path, topic, "message 1", "not finite and of unit norm")
    assert "Imu" in message or "Odometry" in message


def test_an_infinite_odometry_position_is_an_input_error(tmp_path, scans):
    path = hostile_bag(
        tmp_path / "p.bag", "ros1", scans, "odometry position inf", np.random.default_rng(0)
    )
    _refused(path, "/odom", "position", "not finite")


@pytest.mark.parametrize("what", ["row_step 2^32-1", "height 2^31", "width huge", "point_step 0"])
def test_a_pointcloud2_header_larger_than_its_data_is_refused_at_once(tmp_path, scans, what):
    path = hostile_bag(tmp_path / "c.bag", "ros1", scans, what, np.random.default_rng(0))
    t0 = time.perf_counter()
    _refused(path, "cannot read frame 1")
    assert time.perf_counter() - t0 < 5.0  # it used to allocate 4.3 GB over 40 s


# -- PCD -----------------------------------------------------------------------------------------


def _pcd(tmp_path: Path, scans, encoding: str, key: bytes, value: bytes) -> Path:
    path = write_pcd(tmp_path / f"{encoding}.pcd", scans[0], encoding)
    head, sep, body = path.read_bytes().partition(b"\nDATA ")
    lines = [value if ln.split(b" ")[0] == key else ln for ln in head.split(b"\n")]
    path.write_bytes(b"\n".join(lines) + sep + body)
    return path


@pytest.mark.parametrize(
    "key,value,needle",
    [
        (b"VIEWPOINT", b"VIEWPOINT 0 0 0 0 0 0 0", "VIEWPOINT quaternion"),
        (b"VIEWPOINT", b"VIEWPOINT 0 0 0 inf 0 0 0", "VIEWPOINT must be 7 finite numbers"),
        (b"POINTS", b"POINTS 1000000000000", "POINTS 1000000000000 is not WIDTH x HEIGHT"),
        (b"TYPE", b"TYPE X F F", "field 'x' has TYPE X"),
        (b"SIZE", b"SIZE 3 4 4", "field 'x' has TYPE F and SIZE 3"),
        (b"FIELDS", b"FIELDS x y", "FIELDS must include x, y and z"),
    ],
)
@pytest.mark.parametrize("encoding", ["ascii", "binary", "binary_compressed"])
def test_a_pcd_header_open3d_would_choke_on_is_refused(
    tmp_path, scans, encoding, key, value, needle
):
    _refused(_pcd(tmp_path, scans, encoding, key, value), needle)


def test_a_pcd_declaring_a_trillion_points_is_refused(tmp_path, scans):
    path = _pcd(tmp_path, scans, "binary", b"POINTS", b"POINTS 1000000000000")
    data = path.read_bytes().replace(b"WIDTH 300", b"WIDTH 1000000000000")
    path.write_bytes(data)
    _refused(path, "declares 1000000000000 points (at most 50,000,000)")


@pytest.mark.parametrize(
    "encoding,delta",
    [("binary", 100), ("binary_compressed", -100), ("binary_compressed", 100)]
    + [("ascii", -100), ("ascii", 100)],
)
def test_a_pcd_whose_points_disagree_with_its_data_is_refused(tmp_path, scans, encoding, delta):
    """A binary file with fewer declared points than its data holds is read as PCL reads it
    (tests/ingest/test_pcd_as_written.py)."""
    n = len(scans[0].points)
    path = _pcd(tmp_path, scans, encoding, b"POINTS", f"POINTS {n + delta}".encode())
    path.write_bytes(
        path.read_bytes().replace(f"WIDTH {n}".encode(), f"WIDTH {n + delta}".encode())
    )
    _refused(path)


# -- NPZ -----------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "which,needle",
    [
        ("bare npy", "not an NPZ archive"),
        ("empty roll", "'roll' must hold 1 number(s), got shape (0,)"),
        ("empty stamp_ns", "'stamp_ns' must hold 1 number(s)"),
        ("stamp_ns 1e30", "'stamp_ns' must be in 0..2^63-1 ns, got 1e+30"),
        ("stamp_ns inf", "'stamp_ns' must be finite"),
        ("structured points", "unsupported dtype"),
        ("header declares 3e11 elements", "header declares shape (100000000000, 3)"),
        ("points complex", "'points' must be numbers"),
        ("position inf", "'position' must be finite"),
    ],
)
def test_a_hostile_npz_array_is_refused(tmp_path, scans, which, needle):
    path = tmp_path / "scan.npz"
    path.write_bytes(npz_hostile(scans[0].points, which))
    _refused(path, needle)
    with pytest.raises(InputError):
        open_source(path)  # `gpnav info` and the stamp ordering of a folder read it too


def test_a_damaged_deflate_stream_is_an_input_error(tmp_path, scans):
    path = write_npz_scan(tmp_path / "scan.npz", scans[0])
    with zipfile.ZipFile(path) as zf:
        info = zf.getinfo("points.npy")
    data = bytearray(path.read_bytes())
    start = info.header_offset + 30 + len(info.filename) + len(info.extra)
    for k in range(40):
        data[start + 100 + k] ^= 0xFF
    path.write_bytes(bytes(data))
    _refused(path, "cannot read NPZ")


def test_a_zip_bomb_is_refused_before_it_is_inflated(tmp_path, monkeypatch):
    import gpnav.npzfile

    monkeypatch.setattr(gpnav.npzfile, "MAX_NPZ_BYTES", 8 << 20)  # a 24 MiB bomb in the test
    path = tmp_path / "bomb.npz"
    n = (24 << 20) // 24
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as zf:
        with zf.open("points.npy", "w") as f:
            np.lib.format.write_array_header_1_0(
                f, {"descr": "<f8", "fortran_order": False, "shape": (n, 3)}
            )
            f.write(bytes(n * 24))
    assert path.stat().st_size < 100_000
    _refused(path, "NPZ arrays unpack to 25,165,", "(at most 8,388,608 read)")


def test_the_cap_is_on_the_declared_size_of_every_member(tmp_path, scans):
    path = write_npz_scan(tmp_path / "scan.npz", scans[0])
    data = bytearray(path.read_bytes())
    eocd = data.rfind(b"PK\x05\x06")
    (cd_offset,) = struct.unpack_from("<I", data, eocd + 16)
    struct.pack_into("<I", data, cd_offset + 24, 0xFFFFFFF0)  # a member "unpacks" to 4 GiB
    path.write_bytes(bytes(data))
    _refused(path, "NPZ arrays unpack to 4,294,9", "(at most 536,870,912 read)")


def test_good_files_still_read(tmp_path, scans):
    path = write_npz_scan(tmp_path / "scan.npz", scans[0])
    scan = read_npz(path)
    assert np.array_equal(scan.points, scans[0].points) and scan.stamp_ns == scans[0].stamp_ns
    for encoding in ("ascii", "binary", "binary_compressed"):
        p = write_pcd(tmp_path / f"{encoding}.pcd", scans[0], encoding)
        _read_all(p)
