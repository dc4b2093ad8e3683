"""Decode and preprocessing throughput of gpnav's ingest: PointCloud2 decoding against a
per-point ``struct`` loop (the naive reference), and ``preprocess`` on a VLP-16-sized scan.

Run: python benchmarks/bench_ingest.py  (prints medians of repeated runs)
"""

from __future__ import annotations

import statistics
import struct
import time

import numpy as np

from gpnav.config import GridConfig, PreprocessConfig
from gpnav.ingest.pointcloud2 import OUSTER_LAYOUT, VELODYNE_LAYOUT, decode_xyz, encode_pointcloud2
from gpnav.ingest.preprocess import preprocess
from gpnav.ingest.scan import Scan


def _median_s(fn, repeats: int = 7) -> float:
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return statistics.median(times)


def _struct_loop(cloud) -> np.ndarray:
    data = cloud.data.tobytes()
    out = [
        struct.unpack_from("<fff", data, i * cloud.point_step)
        for i in range(cloud.width * cloud.height)
    ]
    return np.asarray(out, dtype=np.float64)


def main() -> None:
    n = 16 * 1875  # one VLP-16 turn
    rng = np.random.default_rng(0)
    points = rng.uniform(-30, 30, (n, 3))
    for name, layout in (("velodyne", VELODYNE_LAYOUT), ("ouster", OUSTER_LAYOUT)):
        cloud = encode_pointcloud2(points, layout, height=16)
        fast = _median_s(lambda c=cloud: decode_xyz(c))
        slow = _median_s(lambda c=cloud: _struct_loop(c), repeats=3)
        assert np.allclose(decode_xyz(cloud), _struct_loop(cloud))
        print(
            f"decode {name} {n} points: {fast * 1e3:.2f} ms ({n / fast / 1e6:.1f} Mpoints/s); "
            f"struct loop {slow * 1e3:.1f} ms; ratio {slow / fast:.0f}x"
        )
    scan = Scan(
        np.c_[rng.uniform(-8, 8, (n, 2)), rng.normal(-0.6, 0.05, n)], 0, roll=0.1, pitch=0.2
    )
    for cfg in (PreprocessConfig(), PreprocessConfig(outlier_neighbours=10)):
        t = _median_s(lambda c=cfg: preprocess(scan, c, GridConfig()))
        kept = len(preprocess(scan, cfg, GridConfig()))
        print(
            f"preprocess {n} points (voxel {cfg.voxel_size_m} m, "
            f"outliers {cfg.outlier_neighbours}): {t * 1e3:.1f} ms -> {kept} points"
        )
    _mcap_check(points, rng)


def _mcap_check(points: np.ndarray, rng: np.random.Generator, frames: int = 100) -> None:
    """The structural MCAP check gpnav runs before rosbags opens a bag, against reading it."""
    import tempfile
    from pathlib import Path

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
        check = _median_s(lambda: check_mcap(storage))
        read = _median_s(lambda: sum(len(s.points) for s in open_source(bag).scans()), repeats=3)
        print(
            f"check_mcap, {frames} VLP-16 frames ({storage.stat().st_size / 1e6:.0f} MB): "
            f"{check * 1e3:.2f} ms; opening and decoding every frame {read * 1e3:.0f} ms "
            f"({check / read * 100:.2f}%)"
        )


if __name__ == "__main__":
    main()
