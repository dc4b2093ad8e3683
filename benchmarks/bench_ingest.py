"""Decode and preprocessing throughput of gpnav's ingest: PointCloud2 decoding against a
per-point ``struct`` loop (the naive reference), and ``preprocess`` on a VLP-16-sized scan.

Run: python benchmarks/bench_ingest.py  (prints medians of repeated runs)
"""

from __future__ import annotations

import struct
import tempfile
from pathlib import Path

import common
import numpy as np

from gpnav.config import GridConfig, PreprocessConfig
from gpnav.ingest.pointcloud2 import OUSTER_LAYOUT, VELODYNE_LAYOUT, decode_xyz, encode_pointcloud2
from gpnav.ingest.preprocess import preprocess
from gpnav.ingest.scan import Scan


def _struct_loop(cloud) -> np.ndarray:
    data = cloud.data.tobytes()
    out = [
        struct.unpack_from("<fff", data, i * cloud.point_step)
        for i in range(cloud.width * cloud.height)
    ]
    return np.asarray(out, dtype=np.float64)


def main() -> None:
    args, record = common.start(__file__, __doc__)
    n = 16 * 1875  # one VLP-16 turn
    rng = np.random.default_rng(0)
    points = rng.uniform(-30, 30, (n, 3))
    rows = []
    for name, layout in (("velodyne", VELODYNE_LAYOUT), ("ouster", OUSTER_LAYOUT)):
        cloud = encode_pointcloud2(points, layout, height=16)
        fast = common.timed(lambda c=cloud: decode_xyz(c))
        slow = common.timed(lambda c=cloud: _struct_loop(c), repeats=3)
        assert np.allclose(decode_xyz(cloud), _struct_loop(cloud))
        rows.append(
            [
                name,
                round(fast.median_s * 1e3, 2),
                round(fast.min_s * 1e3, 2),
                round(fast.max_s * 1e3, 2),
                round(n / fast.median_s / 1e6, 1),
                round(slow.median_s * 1e3, 1),
                round(slow.median_s / fast.median_s),
            ]
        )
    record.table(
        f"decode_xyz of {n} points against a per-point struct loop (median of 7; loop of 3)",
        ["layout", "median ms", "min ms", "max ms", "Mpoints/s", "struct loop ms", "ratio"],
        rows,
    )
    scan = Scan(
        np.c_[rng.uniform(-8, 8, (n, 2)), rng.normal(-0.6, 0.05, n)], 0, roll=0.1, pitch=0.2
    )
    rows = []
    for cfg in (PreprocessConfig(), PreprocessConfig(outlier_neighbours=10)):
        t = common.timed(lambda c=cfg: preprocess(scan, c, GridConfig()))
        kept = len(preprocess(scan, cfg, GridConfig()))
        ms = [round(x * 1e3, 1) for x in (t.median_s, t.min_s, t.max_s)]
        rows.append([cfg.voxel_size_m, cfg.outlier_neighbours, *ms, kept])
    record.table(
        f"preprocess of {n} points (median of 7)",
        ["voxel m", "outlier neighbours", "median ms", "min ms", "max ms", "points kept"],
        rows,
    )
    _mcap_check(record, points, rng)
    record.write()


def _mcap_check(
    record: common.Record, points: np.ndarray, rng: np.random.Generator, frames: int = 100
) -> None:
    """The structural MCAP check gpnav runs before rosbags opens a bag, against reading it."""
    from gpnav.ingest.mcap import check_mcap
    from gpnav.ingest.sources import open_source
    from gpnav.ingest.writers import write_bag

    with tempfile.TemporaryDirectory() as tmp:
        scans = [
            Scan(points + rng.normal(0, 0.01, points.shape), 10**9 * (k + 1), roll=0.0, pitch=0.0)
            for k in range(frames)
        ]
        bag = write_bag(Path(tmp) / "big_mcap", scans, kind="mcap")
        storage = next(bag.glob("*.mcap"))
        check = common.timed(lambda: check_mcap(storage)).median_s
        read = common.timed(
            lambda: sum(len(s.points) for s in open_source(bag).scans()), repeats=3
        ).median_s
        record.table(
            f"check_mcap on a {frames}-frame VLP-16 MCAP bag, against opening and decoding it",
            ["bag MB", "check_mcap ms", "open and decode ms", "share %"],
            [
                [
                    round(storage.stat().st_size / 1e6),
                    round(check * 1e3, 2),
                    round(read * 1e3),
                    round(check / read * 100, 2),
                ]
            ],
        )


if __name__ == "__main__":
    main()
