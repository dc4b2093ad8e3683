"""Scans of known terrains from the simulated VLP-16, for the mapping tests."""

from __future__ import annotations

from collections.abc import Callable

import pytest
import torch

from gpnav.config import LidarConfig
from gpnav.ingest.scan import Scan
from gpnav.simulation.lidar import Lidar
from gpnav.simulation.terrain import Terrain

MakeScan = Callable[..., Scan]


@pytest.fixture(autouse=True)
def _one_thread() -> None:
    torch.set_num_threads(1)


@pytest.fixture(scope="session")
def lidar() -> Lidar:
    """A VLP-16 with half the azimuth samples, to keep the tests fast."""
    return Lidar(LidarConfig(azimuth_samples=900, max_range_m=30.0))


@pytest.fixture
def make_scan(lidar: Lidar) -> MakeScan:
    """``make_scan(terrain, x, y, yaw=0, roll=0, pitch=0, index=0)``: a Scan with its pose; the
    sensor sits 0.6 m above the ground at (x, y)."""

    def make(
        terrain: Terrain,
        x: float,
        y: float,
        yaw: float = 0.0,
        roll: float = 0.0,
        pitch: float = 0.0,
        index: int = 0,
    ) -> Scan:
        stamp_ns = 1_000_000_000 + index * 100_000_000
        return lidar.scan_at(terrain, x, y, 0.6, roll, pitch, yaw, index=index, stamp_ns=stamp_ns)

    return make
