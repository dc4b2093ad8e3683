"""Deterministic sample data: small synthetic scans of a known terrain.

``sample_terrain()`` is the ground truth the tests and examples measure against;
``sample_scans()`` the tilted LiDAR frames of it that ``python -m gpnav.simulation.sample OUT_DIR``
writes in every input format (committed in ``data/sample/``).
"""

from __future__ import annotations

import dataclasses
import sys
from pathlib import Path
from typing import Any

import numpy as np

from gpnav import __version__
from gpnav.atomic import write_json
from gpnav.config import LidarConfig, RobotProfile
from gpnav.grid import GridGeometry
from gpnav.ingest.scan import Scan
from gpnav.simulation.lidar import Lidar
from gpnav.simulation.terrain import Terrain


def sample_height(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Gentle hills and a mild tilt, m: smooth enough for a Husky everywhere."""
    return 0.35 * np.sin(0.35 * x) * np.cos(0.25 * y) + 0.12 * np.sin(0.9 * x + 0.4 * y) + 0.04 * x


def sample_terrain() -> Terrain:
    """The sample terrain, 30 m x 30 m around the origin at 0.05 m."""
    return Terrain.from_function(sample_height, GridGeometry.centred(30.0, 30.0, 0.05), "sample")


SAMPLE_SEED = 0
SAMPLE_START_NS = 1_700_000_000_000_000_000
SAMPLE_PERIOD_NS = 100_000_000  # 10 Hz
SAMPLE_LIDAR = LidarConfig(azimuth_samples=360, max_range_m=12.0, range_noise_m=0.01)
# (x_m, y_m, roll_rad, pitch_rad, yaw_rad) of the sensor base along a short path, tilted.
SAMPLE_POSES: tuple[tuple[float, float, float, float, float], ...] = (
    (-2.0, -1.0, 0.06, -0.10, 0.40),
    (-1.0, -0.6, 0.10, -0.04, 0.45),
    (0.0, -0.2, -0.05, 0.12, 0.50),
    (1.0, 0.3, 0.08, 0.15, 0.55),
)


def sample_scans(seed: int = SAMPLE_SEED) -> list[Scan]:
    """The sample frames: ``Lidar`` scans of ``sample_terrain()`` from ``SAMPLE_POSES``.

    The sensor sits the robot profile's ``sensor_height_m`` above the terrain; points are
    rounded to float32 so that every file format holds them exactly. Same seed -> same scans.
    """
    terrain = sample_terrain()
    lidar = Lidar(SAMPLE_LIDAR)
    scans = []
    for index, (x, y, roll, pitch, yaw) in enumerate(SAMPLE_POSES):
        scan = lidar.scan_at(
            terrain,
            x,
            y,
            RobotProfile().sensor_height_m,
            roll,
            pitch,
            yaw,
            index=index,
            stamp_ns=SAMPLE_START_NS + index * SAMPLE_PERIOD_NS,
            rng=np.random.default_rng([seed, index]),
            source="sample",
        )
        scan.points = scan.points.astype(np.float32).astype(np.float64)
        scan.frame_id = "velodyne"
        scans.append(scan)
    return scans


def write_sample(out_dir: str | Path, seed: int = SAMPLE_SEED) -> dict[str, Any]:
    """Write the sample frames as ``sample.bag`` (ROS1: cloud, Imu, Odometry), ``sample_mcap/``
    (ROS2 MCAP: cloud, Imu, Odometry, tf), ``pcd/`` (binary, pose in VIEWPOINT), ``npz/`` and
    ``manifest.json`` (poses, LiDAR configuration, gpnav version). Returns the manifest."""
    from gpnav.ingest.writers import write_bag, write_npz_scan, write_pcd

    out = Path(out_dir)
    scans = sample_scans(seed)
    write_bag(out / "sample.bag", scans, kind="ros1")
    write_bag(out / "sample_mcap", scans, kind="mcap", tf=True)
    for scan in scans:
        write_pcd(out / "pcd" / f"frame_{scan.index:03d}.pcd", scan, encoding="binary")
        write_npz_scan(out / "npz" / f"frame_{scan.index:03d}.npz", scan)
    manifest = {
        "gpnav_version": __version__,
        "terrain": "sample_terrain() (gpnav.simulation.sample.sample_height)",
        "seed": seed,
        "lidar": dataclasses.asdict(SAMPLE_LIDAR),
        "frames": [
            {
                "index": s.index,
                "stamp_ns": s.stamp_ns,
                "position_m": s.position,
                "roll_rad": s.roll,
                "pitch_rad": s.pitch,
                "yaw_rad": s.yaw,
                "points": len(s.points),
            }
            for s in scans
        ],
        "files": ["sample.bag", "sample_mcap/", "pcd/frame_*.pcd", "npz/frame_*.npz"],
    }
    write_json(out / "manifest.json", manifest)
    return manifest


if __name__ == "__main__":
    if len(sys.argv) != 2:
        raise SystemExit("usage: python -m gpnav.simulation.sample OUT_DIR")
    write_sample(sys.argv[1])
