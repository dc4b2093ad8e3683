"""Deterministic sample data: small synthetic scans of a known terrain.

``sample_terrain()`` is the ground truth the tests and examples measure against.
"""

from __future__ import annotations

import numpy as np

from gpnav.grid import GridGeometry
from gpnav.simulation.terrain import Terrain


def sample_height(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Gentle hills and a mild tilt, m: smooth enough for a Husky everywhere."""
    return (
        0.35 * np.sin(0.35 * x) * np.cos(0.25 * y)
        + 0.12 * np.sin(0.9 * x + 0.4 * y)
        + 0.04 * x
    )


def sample_terrain() -> Terrain:
    """The sample terrain, 30 m x 30 m around the origin at 0.05 m."""
    return Terrain.from_function(sample_height, GridGeometry.centred(30.0, 30.0, 0.05), "sample")
