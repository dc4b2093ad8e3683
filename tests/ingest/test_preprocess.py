"""Levelling, range band, crop, voxel down-sampling and outlier removal."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from gpnav.config import GridConfig, LidarConfig, PreprocessConfig
from gpnav.errors import InputError
from gpnav.grid import GridGeometry, rotation_rpy
from gpnav.ingest.preprocess import preprocess
from gpnav.ingest.scan import Scan
from gpnav.simulation.lidar import Lidar
from gpnav.simulation.terrain import Terrain


def _plane_tilt_deg(points: np.ndarray) -> float:
    a = np.c_[points[:, :2], np.ones(len(points))]
    (gx, gy, _), *_ = np.linalg.lstsq(a, points[:, 2], rcond=None)
    return float(np.degrees(np.arctan(np.hypot(gx, gy))))


@pytest.fixture(scope="module")
def tilted_flat_scan() -> Scan:
    flat = Terrain.from_function(lambda x, y: 0.0 * x, GridGeometry.centred(40.0, 40.0, 0.5))
    roll, pitch = np.radians(10.0), np.radians(15.0)
    lidar = Lidar(LidarConfig(azimuth_samples=720, max_range_m=15.0))
    points, _ = lidar.cast(flat, np.array([0.0, 0.0, 0.6]), rotation_rpy(roll, pitch, 0.4))
    return Scan(points, 0, "velodyne", roll, pitch, 0.4, source="tilted.bag")


def test_levelling_makes_flat_ground_horizontal(tilted_flat_scan):
    cfg = PreprocessConfig(voxel_size_m=0.0)
    levelled = preprocess(tilted_flat_scan, cfg, GridConfig())
    assert len(levelled) > 500
    assert _plane_tilt_deg(levelled) < 0.5
    assert np.median(levelled[:, 2]) == pytest.approx(-0.6, abs=0.01)  # sensor 0.6 m up
    raw = preprocess(tilted_flat_scan, dataclasses.replace(cfg, level=False), GridConfig())
    assert _plane_tilt_deg(raw) > 10.0


def test_range_band_and_map_box(tilted_flat_scan):
    cfg = PreprocessConfig(min_range_m=1.0, max_range_m=4.0, voxel_size_m=0.0)
    p = preprocess(tilted_flat_scan, cfg, GridConfig())
    r = np.hypot(p[:, 0], p[:, 1])
    assert r.min() >= 1.0 and r.max() <= 4.0
    box = dataclasses.replace(cfg, max_range_m=50.0)
    p = preprocess(tilted_flat_scan, box, GridConfig(width_m=4.0, height_m=2.0))
    assert (
        np.abs(p[:, 0]).max() <= 2.0 + box.margin_m and np.abs(p[:, 1]).max() <= 1.0 + box.margin_m
    )
    p3 = preprocess(tilted_flat_scan, dataclasses.replace(cfg, range_3d=True), GridConfig())
    assert np.linalg.norm(p3, axis=1).max() <= 4.0


def test_voxel_and_outlier_removal_are_deterministic():
    rng = np.random.default_rng(3)
    ground = np.c_[rng.uniform(-4, 4, (4000, 2)), rng.normal(-0.6, 0.01, 4000)]
    outliers = np.array([[1.0, 1.0, 2.5], [-2.0, 1.5, 2.8]])
    scan = Scan(np.r_[ground, outliers], 0)
    cfg = PreprocessConfig(voxel_size_m=0.25, outlier_neighbours=10, outlier_std_ratio=2.0)
    a = preprocess(scan, cfg, GridConfig())
    b = preprocess(scan, cfg, GridConfig())
    assert np.array_equal(a, b)
    assert len(a) < 0.5 * len(ground)
    assert a[:, 2].max() < 0.0  # the two floating points are gone
    voxel_only = preprocess(scan, dataclasses.replace(cfg, outlier_neighbours=0), GridConfig())
    assert voxel_only[:, 2].max() > 2.0


def test_nothing_left_is_an_input_error():
    scan = Scan(np.array([[0.1, 0.0, 0.0], [np.nan, 0, 0]]), 0, index=4, source="x.bag")
    with pytest.raises(InputError, match=r"x.bag: frame 4: no point left"):
        preprocess(scan, PreprocessConfig(), GridConfig())
