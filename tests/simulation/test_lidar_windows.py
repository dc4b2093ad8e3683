"""The LiDAR's sector windows skip only ranges where no ray can first meet the ground."""

from __future__ import annotations

import dataclasses

import numpy as np

from gpnav.config import LidarConfig
from gpnav.grid import rotation_rpy
from gpnav.simulation import lidar as L
from gpnav.simulation.environments import environment
from gpnav.simulation.terrain import Terrain


def test_sector_windows_give_the_points_of_a_full_march(monkeypatch):
    b = environment("B")
    surface = Terrain(b.heights, b.geometry, b.name)  # raster: the windows apply
    lidar = L.Lidar(dataclasses.replace(LidarConfig(), max_range_m=6.0, azimuth_samples=600))
    rng = np.random.default_rng(4)
    poses = []
    for x, y in ((-7.0, -7.0), (2.0, 9.0), (-19.0, 20.0), (15.0, 0.0)):  # ridges, a corner
        z = float(b.height(np.array(x), np.array(y))) + 0.6
        rpy = rng.normal(0.0, 0.15, 3)
        poses.append((np.array([x, y, z]), rotation_rpy(*rpy)))
    windowed = [lidar.cast(surface, o, r) for o, r in poses]

    def everywhere(terrain, origin, dirs, reach):
        return np.zeros(len(dirs)), np.full(len(dirs), np.inf)

    monkeypatch.setattr(L, "_sector_windows", everywhere)
    full = [lidar.cast(surface, o, r) for o, r in poses]
    for (p_w, ring_w), (p_f, ring_f) in zip(windowed, full, strict=True):
        assert len(p_f) > 500
        assert np.array_equal(p_w, p_f) and np.array_equal(ring_w, ring_f)
