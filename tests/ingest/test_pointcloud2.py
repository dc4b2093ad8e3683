"""PointCloud2 decoding: driver layouts, padding, byte order, organised clouds, NaNs."""

from __future__ import annotations

import struct

import numpy as np
import pytest

from gpnav.ingest.pointcloud2 import (
    OUSTER_LAYOUT,
    VELODYNE_LAYOUT,
    XYZ64_LAYOUT,
    Cloud,
    PointField,
    decode_xyz,
    encode_pointcloud2,
    read_fields,
)


def _points(n: int, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return rng.uniform(-20, 20, size=(n, 3)).astype(np.float32).astype(np.float64)


def test_velodyne_layout_decodes_every_field_exactly():
    p = _points(40)
    rng = np.random.default_rng(1)
    values = {
        "intensity": rng.uniform(0, 255, 40).astype(np.float32),
        "ring": rng.integers(0, 16, 40).astype(np.uint16),
        "time": rng.uniform(0, 0.1, 40).astype(np.float32),
    }
    cloud = encode_pointcloud2(p, VELODYNE_LAYOUT, values)
    assert cloud.point_step == 22 and len(cloud.data) == 40 * 22
    fields = read_fields(cloud)
    for name, v in values.items():
        assert np.array_equal(fields[name], v)
    assert np.array_equal(decode_xyz(cloud), p)


def test_ouster_layout_with_padding_matches_bytes_packed_by_hand():
    # Two Ouster points packed with struct at the driver's offsets; padding bytes set to 0xAB
    # so that reading them by mistake would show.
    rows = [
        (1.5, -2.25, 0.125, 123456789, 77, 5, 300, 4321),
        (-8.0, 3.0, -1.0, 987654321, 12, 63, 65535, 99999),
    ]
    data = bytearray()
    for x, y, z, t, refl, ring, amb, rng in rows:
        buf = bytearray(b"\xab" * 48)
        struct.pack_into("<fff", buf, 0, x, y, z)
        struct.pack_into("<I", buf, 16, t)
        struct.pack_into("<HHH", buf, 20, refl, ring, amb)
        struct.pack_into("<I", buf, 28, rng)
        data += buf
    cloud = Cloud(
        1, 2, list(OUSTER_LAYOUT.fields), False, 48, 96, np.frombuffer(data, np.uint8), True
    )
    f = read_fields(cloud)
    assert f["t"].tolist() == [123456789, 987654321]
    assert f["reflectivity"].tolist() == [77, 12]
    assert f["ring"].tolist() == [5, 63]
    assert f["ambient"].tolist() == [300, 65535]
    assert f["range"].tolist() == [4321, 99999]
    assert decode_xyz(cloud).tolist() == [list(r[:3]) for r in rows]
    # The encoder writes the same field bytes.
    again = encode_pointcloud2(
        decode_xyz(cloud),
        OUSTER_LAYOUT,
        {k: f[k] for k in ("t", "reflectivity", "ring", "ambient", "range")},
    )
    assert np.array_equal(read_fields(again), f)


def test_big_endian_float64_is_decoded():
    p = _points(10) + 1e-9  # needs float64
    data = b"".join(struct.pack(">ddd", *row) for row in p)
    cloud = Cloud(
        1, 10, list(XYZ64_LAYOUT.fields), True, 24, 240, np.frombuffer(data, np.uint8), True
    )
    assert np.array_equal(decode_xyz(cloud), p)
    assert np.array_equal(decode_xyz(encode_pointcloud2(p, XYZ64_LAYOUT, big_endian=True)), p)


def test_organised_cloud_with_row_padding_and_nans():
    p = _points(24).reshape(4, 6, 3)
    p[1, 2] = np.nan
    p[3, 5, 0] = np.inf
    cloud = encode_pointcloud2(p.reshape(-1, 3), VELODYNE_LAYOUT, height=4, row_padding=7)
    assert (cloud.height, cloud.width, cloud.row_step) == (4, 6, 6 * 22 + 7)
    out = decode_xyz(cloud)
    finite = p.reshape(-1, 3)[np.isfinite(p.reshape(-1, 3)).all(axis=1)]
    assert out.shape == (22, 3)
    assert np.array_equal(out, finite)
    assert decode_xyz(cloud, drop_nonfinite=False).shape == (24, 3)


def test_any_field_order_and_offsets():
    # z first, then x at 12, y at 20 as float64; an unused uint8 field in between.
    fields = [
        PointField("z", 0, 7),
        PointField("flag", 4, 2),
        PointField("x", 12, 7),
        PointField("y", 20, 8),
    ]
    p = _points(5)
    data = bytearray()
    for x, y, z in p:
        buf = bytearray(32)
        struct.pack_into("<f", buf, 0, z)
        struct.pack_into("<B", buf, 4, 1)
        struct.pack_into("<f", buf, 12, x)
        struct.pack_into("<d", buf, 20, y)
        data += buf
    cloud = Cloud(1, 5, fields, False, 32, 160, np.frombuffer(data, np.uint8), True)
    assert np.array_equal(decode_xyz(cloud), p)


def test_short_buffer_and_missing_field_are_errors():
    cloud = encode_pointcloud2(_points(4))
    cloud.data = cloud.data[:-5]
    with pytest.raises(ValueError, match="bytes"):
        decode_xyz(cloud)
    no_z = Cloud(
        1,
        1,
        [PointField("x", 0, 7), PointField("y", 4, 7)],
        False,
        8,
        8,
        np.zeros(8, np.uint8),
        True,
    )
    with pytest.raises(ValueError, match="'z'"):
        decode_xyz(no_z)
