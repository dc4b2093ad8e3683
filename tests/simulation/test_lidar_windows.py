"""The LiDAR's sector windows skip only ranges where no ray can first meet the ground."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from gpnav.config import LidarConfig
from gpnav.grid import rotation_rpy
from gpnav.simulation import lidar as L
from gpnav.simulation.environments import environment
from gpnav.simulation.rugged import pits_terrain
from gpnav.simulation.terrain import Terrain


def _poses(terrain, places, seed):
    rng = np.random.default_rng(seed)
    poses = []
    for x, y in places:
        z = float(terrain.height(np.array(x), np.array(y))) + 0.6
        poses.append((np.array([x, y, z]), rotation_rpy(*rng.normal(0.0, 0.15, 3))))
    return poses


@pytest.mark.parametrize(
    ("terrain", "places"),
    [
        (environment("B"), ((-7.0, -7.0), (2.0, 9.0), (-19.0, 20.0), (15.0, 0.0))),  # a corner
        (pits_terrain(seed=7), ((2.6, 11.7), (1.0, 10.0), (-14.0, 14.0))),  # a 7 m deep pit's rim
    ],
    ids=["env-b-ridges", "pit-walls"],
)
def test_sector_windows_give_the_points_of_a_full_march(monkeypatch, terrain, places):
    surface = Terrain(terrain.heights, terrain.geometry, terrain.name)  # raster: windows apply
    lidar = L.Lidar(dataclasses.replace(LidarConfig(), max_range_m=6.0, azimuth_samples=600))
    poses = _poses(terrain, places, 4)
    windowed = [lidar.cast(surface, o, r) for o, r in poses]

    def everywhere(terrain, origin, dirs, reach):
        return np.zeros(len(dirs)), np.full(len(dirs), np.inf)

    monkeypatch.setattr(L, "_sector_windows", everywhere)
    full = [lidar.cast(surface, o, r) for o, r in poses]
    for (p_w, ring_w), (p_f, ring_f) in zip(windowed, full, strict=True):
        assert len(p_f) > 500
        assert np.array_equal(p_w, p_f) and np.array_equal(ring_w, ring_f)
